#!/usr/bin/env bash
# The main job — for now the plant + recorder demo (issue 6 replaces it with the full S5 mission):
#
#   scripts/run_mission.sh [--duration S] [--out RUN_DIR]
#
# Sets up if needed (scripts/setup.sh), then starts with `ros2 run`, one process per node, on a
# free ROS_DOMAIN_ID with discovery on this host: the recorder, the fault_injector, the lock-step
# plant_simulator (parameters from config/demo.yaml) and a constant-thrust responder standing in
# for the controller. The run ends when the plant reaches max_sim_time (default 60 s of sim time);
# Ctrl-C or any process failing tears everything down, with a non-zero exit code.
# Output: runs/demo-<YYYYmmdd-HHMMSS>/ (or --out) with bag/ (rosbag2 MCAP), logs/ and params.yaml.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
GRAPH_PROG=run_mission.sh
source "$ROOT/scripts/lib/graph.sh"

DURATION=60 OUT=""
while [ $# -gt 0 ]; do
  case $1 in
    --duration) DURATION=${2:?--duration needs seconds}; shift 2;;
    --out) OUT=${2:?--out needs a directory}; shift 2;;
    -h|--help) sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'; exit 0;;
    *) echo "run_mission.sh: unknown argument '$1' (see --help)" >&2; exit 2;;
  esac
done
DURATION=$(python3 -c "import sys, math; d = float(sys.argv[1]); assert math.isfinite(d) and d > 0; print(d)" \
  "$DURATION" 2>/dev/null) || { echo "run_mission.sh: --duration must be a positive number of seconds" >&2; exit 2; }

RUN=${OUT:-$ROOT/runs/demo-$(date +%Y%m%d-%H%M%S)}
graph_setup "$RUN"
PARAMS=$RUN/params.yaml
cp "$ROOT/config/demo.yaml" "$PARAMS"
echo "run_mission.sh: plant + recorder demo, $DURATION s of sim time, ROS_DOMAIN_ID $ROS_DOMAIN_ID -> $RUN"

graph_start recorder usv_sim_pkg recorder --ros-args --params-file "$PARAMS" -p "output:=$RUN/bag"
graph_wait_log recorder "recording all topics" 60
graph_start fault_injector usv_sim_pkg fault_injector --ros-args --params-file "$PARAMS"
graph_wait_log fault_injector "scheduled fault" 60
graph_start plant usv_sim_pkg plant_simulator --ros-args --params-file "$PARAMS" -p "max_sim_time:=$DURATION"
graph_wait_log plant "plant: control_period" 60
graph_wait_log recorder "recording /usv/odom " 30
graph_start_cmd responder python "$ROOT/scripts/lib/thrust_responder.py" --left 60 --right 60 --min-subscribers 2
T0=$SECONDS
graph_wait_exit plant "$(python -c "import sys; print(int(120 + 2 * float(sys.argv[1])))" "$DURATION")"
WALL=$((SECONDS - T0))
graph_stop || graph_fail "a process did not stop cleanly"
grep -q "bag closed" "$RUN/logs/recorder.log" || graph_fail "the recorder did not close the bag" recorder

python - "$RUN/bag" <<'PYEOF'
import sys
from usv_core.recording.reader import BagReader
with BagReader(sys.argv[1]) as bag:
    topics = bag.topics()
    odom = [m for _, _, m in bag.decoded(["/usv/odom"])]
print(f"  {sum(t.message_count for t in topics.values())} messages on {len(topics)} topics:")
for name, t in sorted(topics.items()):
    print(f"    {name:24s} {t.type:36s} {t.message_count:6d}")
if odom:
    p, s = odom[-1].pose.pose.position, odom[-1].header.stamp
    print(f"  final odometry: t = {s.sec + s.nanosec * 1e-9:.1f} s, x = {p.x:.1f} m, y = {p.y:.1f} m")
PYEOF
echo "run_mission.sh: done in ${WALL} s wall; bag: $RUN/bag (logs: $RUN/logs)"
