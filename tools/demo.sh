#!/usr/bin/env bash
# The body of `make demo`, run inside the sourced workspace.
echo "make demo: the locomotion demo does not exist yet (issue: snake-experiment); nothing to run." >&2
exit 1
