# Source this file to use the cell from a shell, like `source install/setup.bash`:
#     source scripts/env.sh
# It activates .venv (and the system's ROS 2 Jazzy when there is one), sets the library and
# prefix paths the ROS 2 wheels need, and sources ros2_ws/install. Run scripts/setup.sh first.

_dualarm_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)"
if [ ! -x "$_dualarm_root/.venv/bin/python" ] || [ ! -f "$_dualarm_root/ros2_ws/install/setup.bash" ]; then
  echo "scripts/env.sh: not set up yet; run: bash scripts/setup.sh" >&2
  return 1 2>/dev/null || exit 1
fi

if [ -f /opt/ros/jazzy/setup.bash ] && [ "${DUALARM_USE_WHEELS:-0}" != 1 ]; then
  # shellcheck disable=SC1091
  . /opt/ros/jazzy/setup.bash
fi
# shellcheck disable=SC1091
. "$_dualarm_root/.venv/bin/activate"

if [ ! -f /opt/ros/jazzy/setup.bash ] || [ "${DUALARM_USE_WHEELS:-0}" = 1 ]; then
  # The wheels install their prefix into the venv. Python re-executes itself once at start
  # to add these libraries (ros_wheels_bootstrapper); with them set here it need not.
  _dualarm_site="$VIRTUAL_ENV/lib/python3.11/site-packages"
  _dualarm_libs="$VIRTUAL_ENV/lib"
  for _dualarm_dir in "$_dualarm_site"/ros_*.libs; do
    [ -d "$_dualarm_dir" ] && _dualarm_libs="$_dualarm_libs:$_dualarm_dir"
  done
  export LD_LIBRARY_PATH="$_dualarm_libs${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
  export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
  case ":${AMENT_PREFIX_PATH:-}:" in
    *":$VIRTUAL_ENV:"*) ;;
    *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
  esac
  case ":${CMAKE_PREFIX_PATH:-}:" in
    *":$VIRTUAL_ENV:"*) ;;
    *) export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;;
  esac
  unset _dualarm_site _dualarm_libs _dualarm_dir
fi

# shellcheck disable=SC1091
. "$_dualarm_root/ros2_ws/install/setup.bash"
export DUALARM_ROOT="$_dualarm_root"
# The graph's DDS as the starter sets it (starter/dds_environment.py): Fast DDS over UDP
# on 127.0.0.1 only, no shared memory, by the profile config/fastdds_localhost.xml under
# ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT (LOCALHOST would add shared memory). A shell
# that chose its own profile file or another range (SUBNET, across machines) keeps it.
case "${FASTRTPS_DEFAULT_PROFILES_FILE:-}|${ROS_LOCALHOST_ONLY:-}|${ROS_AUTOMATIC_DISCOVERY_RANGE:-}" in
  '|1|'*|'|'*'|'|'|'*'|LOCALHOST') _dualarm_localhost=1 ;;
  *) _dualarm_localhost=0 ;;
esac
if [ "$_dualarm_localhost" = 1 ]; then
  export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT
  export FASTRTPS_DEFAULT_PROFILES_FILE="$_dualarm_root/ros2_ws/install/dualarm_control/share/dualarm_control/config/fastdds_localhost.xml"
  unset ROS_STATIC_PEERS ROS_LOCALHOST_ONLY RMW_FASTRTPS_USE_QOS_FROM_XML
fi
unset _dualarm_root _dualarm_localhost
# No ROS_DOMAIN_ID is set here: run_cell.py takes a free one of 100-199 (or --domain-id N)
# and prints it ("run_cell: ROS_DOMAIN_ID=N ..."); to listen in from this shell while it
# runs: export ROS_DOMAIN_ID=N.
