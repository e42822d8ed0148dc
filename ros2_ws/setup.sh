# Source me (bash, zsh or sh): `. ros2_ws/setup.sh`
# Gives a shell with the venv's ROS 2 Jazzy (rclpy), the workspace's packages,
# and every node executable on PATH by its ros2-run name.

# Locate this workspace: bash and zsh know the sourced file; plain sh does not,
# so there we look from the current directory (or honour SNAKE_WS).
if [ -n "${BASH_SOURCE:-}" ]; then
    _snake_ws=$(cd "$(dirname "${BASH_SOURCE}")" && pwd)
elif [ -n "${ZSH_VERSION:-}" ]; then
    _snake_ws=$(cd "$(dirname "${(%):-%x}")" && pwd)
elif [ -n "${SNAKE_WS:-}" ]; then
    _snake_ws=$SNAKE_WS
elif [ -f "$PWD/ros2_ws/setup.sh" ]; then
    _snake_ws=$PWD/ros2_ws
else
    _snake_ws=$PWD
fi
_snake_root=$(dirname "$_snake_ws")
_snake_venv=$_snake_root/.venv

if [ ! -f "$_snake_ws/install/local_setup.sh" ] || [ ! -x "$_snake_venv/bin/python" ]; then
    echo "ros2_ws/setup.sh: workspace not built; run 'make build' in $_snake_root" >&2
    unset _snake_ws _snake_root _snake_venv
    return 1 2>/dev/null || exit 1
fi

export SNAKE_WS=$_snake_ws
export VIRTUAL_ENV=$_snake_venv
export PATH="$_snake_venv/bin:$PATH"

COLCON_CURRENT_PREFIX=$_snake_ws/install
export COLCON_CURRENT_PREFIX
. "$_snake_ws/install/local_setup.sh"
unset COLCON_CURRENT_PREFIX

# local_setup.sh sets AMENT_PREFIX_PATH to the workspace prefixes only; the
# venv is the prefix of rclpy and the standard messages, so keep it on too.
case ":${AMENT_PREFIX_PATH:-}:" in
    *":$_snake_venv:"*) ;;
    *) export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:+$AMENT_PREFIX_PATH:}$_snake_venv" ;;
esac

# ament_python installs node executables under install/<pkg>/lib/<pkg>/ (where
# `ros2 run` looks); put them on PATH by the same names.
for _snake_bin in "$_snake_ws"/install/*/lib/*; do
    [ -d "$_snake_bin" ] || continue
    case "$_snake_bin" in */lib/python*) continue ;; esac
    case ":$PATH:" in
        *":$_snake_bin:"*) ;;
        *) PATH="$_snake_bin:$PATH" ;;
    esac
done
export PATH

: "${ROS_AUTOMATIC_DISCOVERY_RANGE:=LOCALHOST}"
export ROS_AUTOMATIC_DISCOVERY_RANGE

# The cores solve many small dense systems; a multi-threaded OpenBLAS spends
# far longer synchronising than computing on them (snake_sim/blas.py).
: "${OPENBLAS_NUM_THREADS:=1}"
export OPENBLAS_NUM_THREADS

unset _snake_ws _snake_root _snake_venv _snake_bin
