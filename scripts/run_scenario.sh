#!/usr/bin/env bash
# Run one scenario through the node graph and record it:
#
#   scripts/run_scenario.sh <scenario> <controller> [--duration S] [--out DIR] [--no-metrics]
#                           [--live] [--live-port P] [--fault-source announced|estimated]
#                           [--separate-processes]
#
#   <scenario>    a parameter file config/<scenario>.yaml (s2, s3, s4, s5, ...), or the path of one
#                 (<dir>/<name>.yaml: the scenario is called <name>): one section per
#                 node, plus a `scenario` section (duration, settle_time) this script and the
#                 metrics read, and for S2/S5 a `plan_request` section (scripts/plan_request.py);
#                 with a `mission_manager` section (S6) that node makes the plans instead
#   <controller>  traditional | ftc | rbf | rbf_ftc  (the controller's `mode`); for a planning-only
#                 scenario (no plant_simulator section, e.g. s2) the planner instead:
#                 kino_rrt_star_smart | kino_rrt_star | rrt_star_smart | rrt_star
#   --duration S  sim seconds (default: the scenario's `duration`; 0 there = from the plan: path
#                 length / cruise speed + `duration_margin`); the plant's max_sim_time
#   --out DIR     run directory (default runs/<scenario>-<controller>-<YYYYmmdd-HHMMSS>/)
#   --live        also start foxglove_bridge (ws://127.0.0.1:8765; --live-port P: another port)
#                 and print the URL to open in Foxglove with config/foxglove/usv.json
#   --fault-source  announced (default): the controller is told the injector's /usv/fault;
#                 estimated: the fault_estimator runs too and the controller (and the
#                 mission_manager) take its /usv/fault_estimate instead
#                 (-r /usv/fault:=/usv/fault_estimate); the plant always applies the true /usv/fault
#   --separate-processes  the lock-step loop's nodes each as its own process, not together in
#                 one container process (usv_common.container; same nodes, parameters and topics);
#                 implied by --fault-source estimated: the estimator, a process of its own, must
#                 hear the loop from its first step, and nothing in the container waits for it
#                 (the one-by-one start gives it the seconds it needs)
#
# Processes, each started with `ros2 run` and torn down on exit, Ctrl-C or any failure:
#   recorder (bag in DIR/bag); map_loader and planner when the file has sections for them, then
#   one /plan_path request (scripts/plan_request.py; result in DIR/plan.yaml, the path latched on
#   /usv/reference_path in the bag) - or, with a mission_manager section, the mission_manager
#   (the planner's output remapped to /planner/path; it plans from the first odometry, replans,
#   and feeds /usv/reference_path); fault_estimator (--fault-source estimated), then the
#   lock-step loop: fault_injector (if the file has a section for it),
#   plant_simulator (exits at max_sim_time) and controller as one process `loop` (the
#   container: each message between them is handed over within the process, no wake-up of
#   another; the plant's first step waits until it holds the /map and the recorder hears it;
#   the process ends with the plant), or with --separate-processes the fault_injector first,
#   then the plant, then the controller. Logs in DIR/logs/<process>.log, the parameter file and
#   a manifest in DIR (`layout: one-process | separate-processes`).
# While the plant runs, scripts/lib/progress.py shows sim time / duration, real-time factor and ETA
# (in place on a terminal, plain lines otherwise; prefixed with $USV_PROGRESS_LABEL if set).
# At the end, scripts/scenario_metrics.py prints the tracking metrics of the bag.
# Time base: in a tracking scenario every node but the plant (the clock source) and the
# fault_injector runs with use_sim_time:=true, so every stamp and the bag's log times are sim time.
# The injector stamps from the odometry it decides on and needs no clock, so it takes no /clock
# (one reader fewer of the message every step starts with).
# ROS_DOMAIN_ID: the caller's, else a free one from domain_coordinator (held during the run);
# discovery stays on this host (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST

# The usage text is this header: the comment lines before the first line of code.
usage() { sed -n '2,/^[^#]/s/^# \{0,1\}//p' "${BASH_SOURCE[0]}"; exit "${1:-2}"; }
[ $# -ge 2 ] || usage 2
SCENARIO=$1 CONTROLLER=$2
shift 2
DURATION="" OUT="" METRICS=1 LIVE=0 LIVE_PORT=8765 FAULT_SOURCE=announced SEPARATE=0
while [ $# -gt 0 ]; do
  case $1 in
    --duration) DURATION=${2:?--duration needs a value}; shift 2;;
    --fault-source) FAULT_SOURCE=${2:?--fault-source needs announced or estimated}; shift 2;;
    --out) OUT=${2:?--out needs a directory}; shift 2;;
    --no-metrics) METRICS=0; shift;;
    --separate-processes) SEPARATE=1; shift;;
    --live) LIVE=1; shift;;
    --live-port) LIVE=1; LIVE_PORT=${2:?--live-port needs a port}; shift 2;;
    -h|--help) usage 0;;
    *) echo "run_scenario.sh: unknown argument '$1'" >&2; usage 2;;
  esac
done
case $FAULT_SOURCE in announced|estimated) ;; *)
  echo "run_scenario.sh: --fault-source must be announced or estimated, got '$FAULT_SOURCE'" >&2; exit 2;; esac
[ "$FAULT_SOURCE" = estimated ] && SEPARATE=1  # see --separate-processes
if [[ $SCENARIO == *.yaml ]]; then  # a scenario file anywhere (e.g. a campaign run's)
  CONFIG=$(cd "$(dirname "$SCENARIO")" 2>/dev/null && pwd)/$(basename "$SCENARIO")
  SCENARIO=$(basename "$SCENARIO" .yaml)
else
  CONFIG=$ROOT/config/$SCENARIO.yaml
fi
[ -f "$CONFIG" ] || { echo "run_scenario.sh: no scenario file $CONFIG ($(ls "$ROOT/config" | sed -n 's/\.yaml$//p' | tr '\n' ' '))" >&2; exit 2; }
"$ROOT/scripts/setup.sh" >/dev/null
set +u; source "$ROOT/scripts/env.sh"; set -u

# The scenario section: duration and the node sections present.
read -r DEFAULT_DURATION NODES < <(python - "$CONFIG" <<'EOF'
import sys, yaml
cfg = yaml.safe_load(open(sys.argv[1]))
sc = (cfg.get("scenario") or {}).get("ros__parameters") or {}
print(float(sc.get("duration", 0.0)), ",".join(k for k in cfg if k != "scenario"))
EOF
)
has_node() { case ",$NODES," in *",$1,"*) return 0;; *) return 1;; esac; }
TRACKING=0; has_node plant_simulator && TRACKING=1
PLANNING=0; has_node plan_request && PLANNING=1
MISSION=0; has_node mission_manager && MISSION=1
if [ "$TRACKING" = 1 ]; then
  case $CONTROLLER in traditional|ftc|rbf|rbf_ftc) ;; *)
    echo "run_scenario.sh: controller must be traditional, ftc, rbf or rbf_ftc, got '$CONTROLLER'" >&2; exit 2;; esac
  if [ "$MISSION" = 1 ] && { ! has_node map_loader || ! has_node planner; }; then
    echo "run_scenario.sh: $CONFIG has a mission_manager but no map_loader and planner sections" >&2; exit 2
  fi
elif [ "$PLANNING" = 1 ]; then
  case $CONTROLLER in kino_rrt_star_smart|kino_rrt_star|rrt_star_smart|rrt_star) ;; *)
    echo "run_scenario.sh: $SCENARIO plans only; the second argument is the planner (kino_rrt_star_smart," \
         "kino_rrt_star, rrt_star_smart or rrt_star), got '$CONTROLLER'" >&2; exit 2;; esac
  has_node map_loader && has_node planner || {
    echo "run_scenario.sh: $CONFIG has a plan_request but no map_loader and planner sections" >&2; exit 2; }
else
  echo "run_scenario.sh: $CONFIG has neither a plant_simulator nor a plan_request section" >&2; exit 2
fi
[[ $LIVE_PORT =~ ^[0-9]+$ ]] && [ "$LIVE_PORT" -le 65535 ] || {
  echo "run_scenario.sh: --live-port must be a TCP port number (0-65535), got '$LIVE_PORT'" >&2; exit 2; }
# The scenario's `vessel` section (overrides of the vessel config, e.g. hull.safety_margin): the
# nodes that read the vessel get the packaged config with them, written into the run directory.
VESSEL_YAML=""
if has_node vessel; then
  VESSEL_YAML=$(python - "$CONFIG" <<'EOF'
import sys, yaml
from usv_core.errors import ConfigError
from usv_core.scenario_file import ScenarioFile
from usv_core.vessel import vessel_with_overrides
try:
    print(yaml.safe_dump(vessel_with_overrides(ScenarioFile.load(sys.argv[1]).section("vessel"))[0], sort_keys=False))
except ConfigError as exc:
    sys.exit(f"run_scenario.sh: {exc}")
EOF
) || exit 2
fi
DURATION=${DURATION:-$DEFAULT_DURATION}
# as a float (ROS refuses an integer for a double parameter); 0 = from the plan (planning scenarios)
DURATION=$(python -c "import sys; d = float(sys.argv[1]); assert d > 0 or (d == 0 and sys.argv[2] == '1' and sys.argv[3] == '0'); print(d)" \
  "$DURATION" "$PLANNING" "$MISSION" 2>/dev/null) || {
  echo "run_scenario.sh: duration must be a number > 0 s (--duration or scenario.duration; 0 only with a plan_request, not with a mission_manager)" >&2; exit 2; }

STAMP=$(date +%Y%m%d-%H%M%S)
RUN=${OUT:-$ROOT/runs/$SCENARIO-$CONTROLLER-$STAMP}
# Process management (`ros2 run` processes, teardown on exit / Ctrl-C / any failure, a held
# ROS_DOMAIN_ID): scripts/lib/graph.sh.
GRAPH_PROG=run_scenario.sh
source "$ROOT/scripts/lib/graph.sh"
graph_setup "$RUN"
cp "$CONFIG" "$RUN/params.yaml"
VESSEL_ARGS=()
if [ -n "$VESSEL_YAML" ]; then
  printf '%s\n' "$VESSEL_YAML" >"$RUN/vessel.yaml"
  VESSEL_ARGS=(-p "vessel_config:=$RUN/vessel.yaml")
fi
# One time base: with a plant, every other node takes the plant's /clock.
SIM_TIME=()
[ "$TRACKING" = 1 ] && SIM_TIME=(-p use_sim_time:=true)
start() {  # start <name> <package> <executable> [ros args...]: ros2 run with the scenario's parameters
  local name=$1 pkg=$2 exe=$3
  shift 3
  local clock=("${SIM_TIME[@]}") vessel=()
  [ "$exe" = plant_simulator ] && clock=()  # the clock source
  [ "$exe" = fault_injector ] && clock=()   # its stamps are the odometry's: no /clock needed
  case $exe in controller|fault_estimator|fault_injector|map_loader|mission_manager|planner|plant_simulator)
    vessel=("${VESSEL_ARGS[@]}");; esac
  graph_start "$name" "$pkg" "$exe" --ros-args --params-file "$RUN/params.yaml" "${clock[@]}" "${vessel[@]}" "$@"
}

GIT=$(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo unknown)
cat >"$RUN/run.yaml" <<EOF
scenario: $SCENARIO
$([ "$TRACKING" = 1 ] && echo "controller: $CONTROLLER" || echo "planner: $CONTROLLER")
$([ "$TRACKING" = 1 ] && echo "fault_source: $FAULT_SOURCE")
duration: $DURATION
started: "$(date -Iseconds)"
git_commit: $GIT$(git -C "$ROOT" diff --quiet HEAD 2>/dev/null || echo " (with local changes)")
ros_domain_id: $ROS_DOMAIN_ID
command: "scripts/run_scenario.sh $SCENARIO $CONTROLLER --duration $DURATION$([ "$FAULT_SOURCE" = announced ] || echo " --fault-source $FAULT_SOURCE")$([ "$SEPARATE" = 0 ] || [ "$FAULT_SOURCE" = estimated ] || echo " --separate-processes")"
$([ "$TRACKING" = 1 ] && echo "layout: $([ "$SEPARATE" = 1 ] && echo separate-processes || echo one-process)")
params: params.yaml
bag: bag
EOF
if [ "$TRACKING" = 1 ]; then
  echo "run_scenario.sh: $SCENARIO with the $CONTROLLER controller ($FAULT_SOURCE faults), $DURATION s sim time$([ "$DURATION" = 0.0 ] && echo " (= from the plan)"), domain $ROS_DOMAIN_ID -> $RUN"
else
  echo "run_scenario.sh: $SCENARIO, planning with $CONTROLLER, domain $ROS_DOMAIN_ID -> $RUN"
fi

start recorder usv_sim_pkg recorder -p "output:=$RUN/bag"
graph_wait_log recorder "recording all topics|recording \[" 60
if [ "$LIVE" = 1 ]; then
  start foxglove_bridge usv_sim_pkg foxglove_bridge -p "port:=$LIVE_PORT"
  graph_wait_log foxglove_bridge "Foxglove WebSocket server on" 60
  URL=$(sed -n 's/.*Foxglove WebSocket server on \(ws:[^ ]*\).*/\1/p' "$RUN/logs/foxglove_bridge.log" | head -1)
  echo "run_scenario.sh: live view: open Foxglove on $URL with the layout $ROOT/config/foxglove/usv.json"
  echo "  (Foxglove web app: https://app.foxglove.dev/~/view?ds=foxglove-websocket&ds.url=$URL)"
fi
if has_node map_loader; then start map_loader usv_planner_pkg map_loader; graph_wait_log map_loader "/map: " 120; fi
if has_node planner; then
  if [ "$MISSION" = 1 ]; then start planner usv_planner_pkg planner -r /usv/reference_path:=/planner/path
  else start planner usv_planner_pkg planner; fi
fi
if [ "$MISSION" = 1 ]; then
  graph_wait_log planner "/map: " 120           # the planner has converted the chart
  # its fault input as the controller's: the injector's /usv/fault, or the estimator's
  if [ "$FAULT_SOURCE" = estimated ]; then start mission_manager usv_planner_pkg mission_manager -r /usv/fault:=/usv/fault_estimate
  else start mission_manager usv_planner_pkg mission_manager; fi
  graph_wait_log mission_manager "goal \\(" 60
elif [ "$PLANNING" = 1 ]; then
  graph_wait_log planner "/map: " 120           # the planner has converted the chart
  PLAN_ARGS=(--params "$RUN/params.yaml" --out "$RUN/plan.yaml")
  if [ "$TRACKING" = 1 ]; then PLAN_ARGS+=(--sim-time); else PLAN_ARGS+=(--planner "$CONTROLLER"); fi
  graph_start_cmd plan_request python "$ROOT/scripts/plan_request.py" "${PLAN_ARGS[@]}"
  graph_wait_exit plan_request 600
  cat "$RUN/logs/plan_request.log"
  graph_wait_log recorder "recording /usv/reference_path " 60
  if [ "$TRACKING" = 1 ] && [ "$DURATION" = 0.0 ]; then
    # 0 = long enough to track the whole plan at the controller's cruise speed, plus the margin
    DURATION=$(python - "$RUN/params.yaml" "$RUN/plan.yaml" <<'EOF'
import sys, yaml
cfg, plan = yaml.safe_load(open(sys.argv[1])), yaml.safe_load(open(sys.argv[2]))
sc = (cfg.get("scenario") or {}).get("ros__parameters") or {}
ctrl = (cfg.get("controller") or {}).get("ros__parameters") or {}
cruise = float((ctrl.get("reference") or {}).get("cruise_speed", 0.8))
print(round(plan["path_length_m"] / cruise + float(sc.get("duration_margin", 60.0)), 1))
EOF
)
    sed -i "s/^duration: 0.0$/duration: $DURATION/" "$RUN/run.yaml"
    echo "run_scenario.sh: tracking for $DURATION s of sim time (planned path length / cruise speed + margin)"
  fi
fi
if [ "$TRACKING" = 0 ]; then
  # Planning only (S2): the bag holds /map, the path and the tree once the recorder records them.
  graph_wait_log recorder "recording /planner/tree " 60
  sleep 1  # the recorder flushes at least every flush_period (<= 0.2 s); let the last latched messages land
  graph_stop || graph_fail "a process failed when the graph was stopped"
  grep -q "bag closed" "$RUN/logs/recorder.log" || { echo "run_scenario.sh: the recorder did not close the bag" >&2; exit 1; }
  python - "$RUN/bag" <<'EOF' || exit 1
import sys
from usv_core.recording.reader import BagReader
with BagReader(sys.argv[1]) as bag:
    counts = {name: t.message_count for name, t in bag.topics().items()}
missing = [t for t in ("/map", "/usv/reference_path", "/planner/tree") if not counts.get(t)]
if missing:
    sys.exit(f"run_scenario.sh: the bag has no {missing} (recorded: {counts})")
EOF
  echo "run_scenario.sh: done; bag: $RUN/bag, plan: $RUN/plan.yaml"
  exit 0
fi
# The lock-step loop. NODE_ARGS: ROS arguments of one node, prefixed with its name (a container
# hands a bare -p or -r to each of its nodes).
NODE_ARGS=()
node_arg() { NODE_ARGS+=("$1" "$2:$3"); }  # node_arg -p|-r NODE ARG
node_arg -p plant_simulator "max_sim_time:=$DURATION"
node_arg -p controller "mode:=$CONTROLLER"
# Lock-step with the injector: each step waits until it has heard the odometry (and published the
# fault it fired), so a scheduled onset is the same control period on a loaded machine.
if has_node fault_injector; then node_arg -p plant_simulator wait_for_injector:=true; fi
if [ "$FAULT_SOURCE" = estimated ]; then
  # Up before the plant, so it hears the run's odometry and commands from t = 0; recorded from its start.
  start fault_estimator usv_control_pkg fault_estimator -p use_sim_time:=true
  graph_wait_log fault_estimator "fault estimator: " 60
  for topic in /usv/fault_estimate /fault_estimator/status; do graph_wait_log recorder "recording $topic " 60; done
  # The controller answers each odometry once the estimator has decided on it (its status), so a
  # fault acts from the step it was decided on (announce_delay 0), as in the core loop.
  # (The plant need not wait for the estimator as well: the command it waits for comes after it.)
  node_arg -r controller /usv/fault:=/usv/fault_estimate
  node_arg -p controller wait_for_estimator:=true
fi
if [ "$SEPARATE" = 0 ]; then
  # One process. The plant takes its first step once it holds the /map (collision checking from
  # t = 0) and the recorder hears its outputs (the bag holds the run from t = 0); the controller
  # answers once the recorder hears its own (wait_for_subscriber in the parameter file).
  LOOP=()
  has_node fault_injector && LOOP+=(usv_sim_pkg.fault_injector_node:FaultInjectorNode)
  LOOP+=(usv_sim_pkg.plant_simulator_node:PlantSimulatorNode usv_control_pkg.controller_node:ControllerNode)
  node_arg -p plant_simulator wait_for_subscriber:=recorder
  if has_node map_loader; then node_arg -p plant_simulator wait_for_map:=true; fi
  node_arg -p controller use_sim_time:=true  # as every node but the plant and the injector
  graph_start loop usv_common container "${LOOP[@]}" --ros-args --params-file "$RUN/params.yaml" \
    "${VESSEL_ARGS[@]}" "${NODE_ARGS[@]}"
  graph_wait_log loop "\\[controller\\]: .*controller \\(" 60
  # The plant holds its first step by itself; these bounded waits turn a start that cannot
  # complete (a refused /map; a recorder `topics` list without one of the plant's per-step
  # topics, which wait_for_subscriber would wait for: use --separate-processes then) into a
  # named failure.
  if has_node map_loader; then graph_wait_log loop "\\[plant_simulator\\]: collision checking against" 120; fi
  for topic in /clock /usv/odom /tf /usv/thrust_actual /usv/disturbance /usv/collision; do
    graph_wait_log recorder "recording $topic " 60
  done
  PLANT=loop
else
  if has_node fault_injector; then start fault_injector usv_sim_pkg fault_injector; graph_wait_log fault_injector "scheduled fault" 60; fi
  # (each process applies the arguments prefixed with its node's name, and no other)
  start plant usv_sim_pkg plant_simulator "${NODE_ARGS[@]}"
  graph_wait_log plant "plant: control_period" 60
  # With a chart, collision checking must cover the run from t = 0: the plant has to hold the latched
  # /map (a large message; under load it can take seconds) before the controller makes it step.
  if has_node map_loader; then graph_wait_log plant "collision checking against" 120; fi
  # The plant waits for the first command (republishing its odometry); the controller answers only
  # once the recorder hears its outputs (wait_for_subscriber). Start it once the recorder
  # records the plant's topics, so the bag holds the run from t = 0.
  for topic in /clock /usv/odom /usv/thrust_actual; do graph_wait_log recorder "recording $topic " 60; done
  start controller usv_control_pkg controller "${NODE_ARGS[@]}"
  graph_wait_log controller "controller \\(" 60
  PLANT=plant
fi

# Lock-step runs much faster than real time; a wall-clock cap guards against a hung graph.
LIMIT=$(python -c "import sys; print(int(120 + 2 * float(sys.argv[1])))" "$DURATION")
T0=$(date +%s.%N)
# Progress from /clock (scripts/lib/progress.py): in place on a terminal, plain lines otherwise;
# it ends by itself at the duration or when this script is gone.
python "$ROOT/scripts/lib/progress.py" --duration "$DURATION" --label "${USV_PROGRESS_LABEL:-}" &
PROGRESS_PID=$!
graph_wait_exit "$PLANT" "$LIMIT"  # fails if the plant exits non-zero, another process dies, or the cap passes
WALL=$(python -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.2f}')" "$T0" "$(date +%s.%N)")
kill "$PROGRESS_PID" 2>/dev/null || true
wait "$PROGRESS_PID" 2>/dev/null || true

# Stop the others (reverse order) so the recorder closes the bag last.
graph_stop || graph_fail "a process failed when the graph was stopped"
grep -q "bag closed" "$RUN/logs/recorder.log" || { echo "run_scenario.sh: the recorder did not close the bag" >&2; exit 1; }
echo "wall_seconds: $WALL" >>"$RUN/run.yaml"
echo "run_scenario.sh: done in ${WALL} s wall; bag: $RUN/bag"
if [ "$METRICS" = 1 ]; then
  python "$ROOT/scripts/scenario_metrics.py" "$RUN"
fi
