#!/usr/bin/env bash
# colcon-build every package of the repository into ros2_ws/ against the venv's
# ROS 2 Jazzy. Python packages are symlink-installed so that editing a .py file
# needs no rebuild.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
venv="$root/.venv"
ws="$root/ros2_ws"
export PATH="$venv/bin:$PATH"
export VIRTUAL_ENV="$venv"
export AMENT_PREFIX_PATH="$venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export CMAKE_PREFIX_PATH="$venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
export PYTHONWARNINGS="ignore::DeprecationWarning,ignore::UserWarning"
cd "$root"
mkdir -p "$ws/log"
# The packages are the root's folders with a package.xml; colcon must not crawl
# the root itself, which would also find the copies under .venv/ and ros2_ws/.
packages=()
for manifest in */package.xml; do packages+=("$(dirname "$manifest")"); done
colcon --log-base "$ws/log" build \
    --base-paths "${packages[@]}" \
    --build-base "$ws/build" --install-base "$ws/install" \
    --symlink-install \
    --cmake-args -DPython3_EXECUTABLE="$venv/bin/python" -DBUILD_TESTING=OFF \
    > "$ws/log/last_build.txt" 2>&1 || { cat "$ws/log/last_build.txt" >&2; exit 1; }
tail -n 3 "$ws/log/last_build.txt"
