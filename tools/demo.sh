#!/usr/bin/env bash
# `make demo` (run inside the sourced workspace): three concertina cycles in the
# paper's pipe through the node graph (snake-experiment ends with the per-cycle
# table), then where things are.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${DEMO_OUT:-$root/out/demo}
if [ -e "$out" ]; then
    rm -rf "$out.previous"
    mv "$out" "$out.previous"
fi
start=$(date +%s)
snake-experiment locomotion --cycles 3 --out "$out" "$@"
python - "$out" "$(( $(date +%s) - start ))" <<'PY'
import json
import sys
from pathlib import Path

out = Path(sys.argv[1])
s = json.loads((out / "summary.json").read_text())
print()
print(f"bag:     {out / s['bags'][0]}")
print(f"summary: {out / 'summary.json'}")
for f in s["figures"]:
    print(f"figure:  {out / f}")
print(f"({sys.argv[2]} s)")
PY
# Watching it: live_view serves the graph of its ROS domain to Foxglove, and
# snake-experiment runs on the caller's ROS_DOMAIN_ID when one is set.
domain=${ROS_DOMAIN_ID:-42}
cat <<TXT

Watch it live in Foxglove (docs/live_view.md):
  another shell:  . ros2_ws/setup.sh && ROS_DOMAIN_ID=$domain live_view
  this shell:     . ros2_ws/setup.sh && ROS_DOMAIN_ID=$domain bash tools/demo.sh --param sim.real_time_factor:=1.0
  Foxglove:       Open connection -> Foxglove WebSocket -> ws://localhost:8765,
                  Layout -> Import from file -> docs/foxglove/snake_layout.json
                  (the same layout opens the bag above: Open local file -> its .mcap)
TXT
