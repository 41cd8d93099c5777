# Source me: `source scripts/env.sh` gives a shell where `ros2 run <pkg> <exe>` works for every
# executable of the stack, with DDS discovery restricted to this host and its transports to
# loopback (Fast DDS profile usv_common/dds/fastdds_loopback.xml). Opt-in for a graph on the
# network: `USV_TRANSPORT=network source scripts/env.sh` (docs/security.md).
_usv_root=$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
case ${USV_TRANSPORT:-loopback} in
  loopback) export FASTRTPS_DEFAULT_PROFILES_FILE="$_usv_root/usv_common/dds/fastdds_loopback.xml";;
  network)
    export FASTRTPS_DEFAULT_PROFILES_FILE="$_usv_root/usv_common/dds/fastdds_network.xml"
    echo "env.sh: USV_TRANSPORT=network - every host that reaches this one can read and command the graph (docs/security.md)" >&2;;
  *) echo "env.sh: USV_TRANSPORT must be loopback or network, got '$USV_TRANSPORT'" >&2
     return 1 2>/dev/null || exit 1;;
esac
if [ ! -f "$_usv_root/install/setup.bash" ] || [ ! -x "$_usv_root/.venv/bin/python" ]; then
  echo "env.sh: not set up yet; run $_usv_root/scripts/setup.sh first" >&2
  return 1 2>/dev/null || exit 1
fi
_usv_nounset=0; case $- in *u*) _usv_nounset=1; set +u;; esac
[ -f /opt/ros/jazzy/setup.bash ] && source /opt/ros/jazzy/setup.bash
source "$_usv_root/.venv/bin/activate"
if [ ! -f /opt/ros/jazzy/setup.bash ]; then
  # The venv is the ROS prefix (ENVIRONMENT.md); set the library path once instead of letting
  # every Python re-exec itself to do it.
  export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
  case ":${LD_LIBRARY_PATH:-}:" in *":$VIRTUAL_ENV/lib:"*) ;; *)
    for _usv_d in "$VIRTUAL_ENV"/lib/python3*/site-packages/ros_*.libs; do
      [ -d "$_usv_d" ] && LD_LIBRARY_PATH="$_usv_d${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
    done
    export LD_LIBRARY_PATH="$VIRTUAL_ENV/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}";;
  esac
  export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
fi
source "$_usv_root/install/setup.bash"
# No ros2cli on these registries: use the small fallback only when no real `ros2` exists.
if ! command -v ros2 >/dev/null 2>&1; then
  export PATH="$_usv_root/scripts/bin:$PATH"
fi
export USV_ROOT="$_usv_root"
export MPLBACKEND=Agg
export PYTHONUNBUFFERED=1
[ "$_usv_nounset" = 1 ] && set -u
unset _usv_root _usv_d _usv_nounset
