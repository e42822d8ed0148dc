#!/bin/bash
# Source ROS 2 Jazzy and the snake workspace, then run the command
# (e.g. `ros2 run snake_gait gait_planner`).
set -e
# shellcheck disable=SC1090,SC1091
source "/opt/ros/${ROS_DISTRO:-jazzy}/setup.bash"
# shellcheck disable=SC1091
source /opt/snake/setup.bash
exec "$@"
