#!/bin/sh
# Print the first CPython 3.10-3.13 on this machine that can make a venv and has
# its C headers (rosidl compiles Python extensions). The ROS 2 Jazzy wheels on
# PyPI exist only for these versions.
for candidate in ${PYTHON:-} python3.12 python3.11 python3.13 python3.10 python3; do
    [ -n "$candidate" ] || continue
    if "$candidate" -c '
import sys, sysconfig, os, venv, ensurepip
ok = (3, 10) <= sys.version_info[:2] <= (3, 13) and sys.implementation.name == "cpython"
ok = ok and os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h"))
sys.exit(0 if ok else 1)' >/dev/null 2>&1; then
        command -v "$candidate"
        exit 0
    fi
done
echo "error: no usable CPython 3.10-3.13 found (need the interpreter, its venv/ensurepip modules and Python.h)." >&2
echo "       On Debian/Ubuntu: apt-get install python3 python3-venv python3-dev; or set PYTHON=/path/to/python3.X" >&2
exit 1
