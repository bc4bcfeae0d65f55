#!/usr/bin/env bash
# Install what the ROS 1 integration needs and create .venv-ros, the interpreter the nodes run
# with. Idempotent and fast when everything is in place.
#
#   bash scripts/setup_ros.sh           # the ROS core and .venv-ros
#   bash scripts/setup_ros.sh --rviz    # also Debian's RViz 1 (hybrid-planner ros launch --rviz)
#
# * Debian's ROS 1 core (python3-rospy, roscore, roslaunch, rosbag, message packages, ...):
#   installed with apt-get when missing (as root, or through sudo).
# * .venv-ros: a venv of the system interpreter (/usr/bin/python3, which sees Debian's ROS
#   packages) with --system-site-packages and this project installed editable, so one
#   interpreter imports both rospy and planner. planner/ros1/launch.py and the launch file use
#   .venv-ros/bin/python (override with HYBRID_PLANNER_ROS_PYTHON).
# * numba's compiled-code cache of that interpreter goes to .venv-ros/numba-cache (a .pth
#   file sets NUMBA_CACHE_DIR), so it never overwrites the cache of the main .venv, and it is
#   warmed here so the nodes start in a second or two.
# * move_base's action (python3-actionlib, python3-move-base-msgs, std_srvs) and
#   dynamic_reconfigure; Debian's dynparam (/usr/lib/dynamic_reconfigure/dynparam) finds its
#   package through /usr/share/dynamic_reconfigure/package.xml, which only
#   libdynamic-reconfigure-config-init-mutex-dev ships (and it imports roslib). rosnode, rosservice and tf-tools
#   (tf_monitor, view_frames, tf_echo) are there for debugging.
# * --rviz: also Debian's rviz package (RViz 1.14), for `hybrid-planner ros launch --rviz`
#   and the launch file's rviz:=true (ros/hybrid_planner_ros/rviz/nav.rviz).
set -euo pipefail
cd "$(dirname "$0")/.."
root="$(pwd)"
SYS_PY=/usr/bin/python3
PKGS=(
    python3-rospy python3-rosmaster python3-roslaunch python3-rostopic python3-rosbag
    python3-rosparam python3-nav-msgs python3-geometry-msgs python3-sensor-msgs
    python3-tf2-msgs python3-tf2-ros python3-visualization-msgs python3-std-msgs
    python3-rosgraph-msgs python3-dynamic-reconfigure python3-actionlib
    python3-move-base-msgs python3-std-srvs python3-rosnode python3-rosservice tf-tools
    libdynamic-reconfigure-config-init-mutex-dev python3-roslib python3-venv
)
for arg in "$@"; do
    case "$arg" in
        --rviz) PKGS+=(rviz) ;;
        -h | --help) sed -n '2,20p' "$0"; exit 0 ;;
        *) echo "setup_ros: unknown option $arg (options: --rviz)" >&2; exit 2 ;;
    esac
done
missing=()
for p in "${PKGS[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing+=("$p")
    fi
done
if [ "${#missing[@]}" -gt 0 ]; then
    echo "setup_ros: installing ${missing[*]}"
    SUDO=""
    [ "$(id -u)" = "0" ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi
if ! "$SYS_PY" -c "import rospy, rosbag, tf2_ros" 2>/dev/null; then
    echo "setup_ros: $SYS_PY cannot import rospy after the install" >&2
    exit 1
fi
venv=.venv-ros
if [ -x "$venv/bin/python" ] && ! "$venv/bin/python" -c "import rospy" 2>/dev/null; then
    rm -rf "$venv"  # a venv of another interpreter: start again
fi
if [ ! -x "$venv/bin/python" ]; then
    "$SYS_PY" -m venv --system-site-packages "$venv"
fi
site="$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
pth="$site/hybrid_planner_ros_env.pth"
line="import os; os.environ.setdefault('NUMBA_CACHE_DIR', '$root/$venv/numba-cache')"
if [ ! -f "$pth" ] || [ "$(cat "$pth")" != "$line" ]; then
    echo "$line" >"$pth"
fi
stamp="$venv/.installed"
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ] \
    || ! "$venv/bin/python" -c "import planner, numba, scipy" 2>/dev/null; then
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -e .
    touch "$stamp"
fi
# Warm numba's cache for the nodes (a no-op when it is current).
"$venv/bin/python" - <<'PY'
from planner.sim.scenario import load_scenario

sim = load_scenario("maps/scenarios/wall_goal.yaml").make_simulator()
sim.run(max_steps=3)
PY
echo "setup_ros: ROS 1 ready ($venv/bin/python)"
