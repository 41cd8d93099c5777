#!/usr/bin/env bash
# Run one scenario through the node graph and record it:
#
#   scripts/run_scenario.sh <scenario> <controller> [--duration S] [--out DIR] [--no-metrics]
#
#   <scenario>    a parameter file config/<scenario>.yaml (s2, s3, s4, s5, ...): one section per
#                 node, plus a `scenario` section (duration, settle_time) this script and the
#                 metrics read, and for S2/S5 a `plan_request` section (scripts/plan_request.py)
#   <controller>  traditional | rbf | rbf_ftc  (the controller's `mode`); for a planning-only
#                 scenario (no plant_simulator section, e.g. s2) the planner instead:
#                 kino_rrt_star_smart | kino_rrt_star | rrt_star_smart | rrt_star
#   --duration S  sim seconds (default: the scenario's `duration`; 0 there = from the plan: path
#                 length / cruise speed + `duration_margin`); the plant's max_sim_time
#   --out DIR     run directory (default runs/<scenario>-<controller>-<YYYYmmdd-HHMMSS>/)
#
# Processes, each started with `ros2 run` and torn down on exit, Ctrl-C or any failure:
#   recorder (bag in DIR/bag); map_loader and planner when the file has sections for them, then
#   one /plan_path request (scripts/plan_request.py; result in DIR/plan.yaml, the path latched on
#   /usv/reference_path in the bag); fault_injector (if the file has a section for it),
#   plant_simulator (lock-step, exits at max_sim_time), controller. Logs in DIR/logs/, the
#   parameter file and a manifest in DIR.
# At the end, scripts/scenario_metrics.py prints the tracking metrics of the bag.
# ROS_DOMAIN_ID: the caller's, else a free one from domain_coordinator (held during the run);
# discovery stays on this host (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST

usage() { sed -n '2,20p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit "${1:-2}"; }
[ $# -ge 2 ] || usage 2
SCENARIO=$1 CONTROLLER=$2
shift 2
DURATION="" OUT="" METRICS=1
while [ $# -gt 0 ]; do
  case $1 in
    --duration) DURATION=${2:?--duration needs a value}; shift 2;;
    --out) OUT=${2:?--out needs a directory}; shift 2;;
    --no-metrics) METRICS=0; shift;;
    -h|--help) usage 0;;
    *) echo "run_scenario.sh: unknown argument '$1'" >&2; usage 2;;
  esac
done
CONFIG=$ROOT/config/$SCENARIO.yaml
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
if [ "$TRACKING" = 1 ]; then
  case $CONTROLLER in traditional|rbf|rbf_ftc) ;; *)
    echo "run_scenario.sh: controller must be traditional, rbf or rbf_ftc, got '$CONTROLLER'" >&2; exit 2;; esac
elif [ "$PLANNING" = 1 ]; then
  case $CONTROLLER in kino_rrt_star_smart|kino_rrt_star|rrt_star_smart|rrt_star) ;; *)
    echo "run_scenario.sh: $SCENARIO plans only; the second argument is the planner (kino_rrt_star_smart," \
         "kino_rrt_star, rrt_star_smart or rrt_star), got '$CONTROLLER'" >&2; exit 2;; esac
  has_node map_loader && has_node planner || {
    echo "run_scenario.sh: $CONFIG has a plan_request but no map_loader and planner sections" >&2; exit 2; }
else
  echo "run_scenario.sh: $CONFIG has neither a plant_simulator nor a plan_request section" >&2; exit 2
fi
DURATION=${DURATION:-$DEFAULT_DURATION}
# as a float (ROS refuses an integer for a double parameter); 0 = from the plan (planning scenarios)
DURATION=$(python -c "import sys; d = float(sys.argv[1]); assert d > 0 or (d == 0 and sys.argv[2] == '1'); print(d)" \
  "$DURATION" "$PLANNING" 2>/dev/null) || {
  echo "run_scenario.sh: duration must be a number > 0 s (--duration or scenario.duration; 0 only with a plan_request)" >&2; exit 2; }

STAMP=$(date +%Y%m%d-%H%M%S)
RUN=${OUT:-$ROOT/runs/$SCENARIO-$CONTROLLER-$STAMP}
if [ -e "$RUN" ] && [ -n "$(ls -A "$RUN" 2>/dev/null)" ]; then
  echo "run_scenario.sh: $RUN exists and is not empty" >&2; exit 2
fi
mkdir -p "$RUN/logs"
cp "$CONFIG" "$RUN/params.yaml"

PIDS=() NAMES=()
DOMAIN_HOLDER_PID=""
teardown() {
  local code=$?
  trap - EXIT INT TERM
  local i
  for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do        # reverse start order: the recorder last
    kill -INT "${PIDS[i]}" 2>/dev/null || true
    local deadline=$((SECONDS + 10))
    while kill -0 "${PIDS[i]}" 2>/dev/null && [ $SECONDS -lt $deadline ]; do sleep 0.1; done
    if kill -0 "${PIDS[i]}" 2>/dev/null; then
      echo "run_scenario.sh: ${NAMES[i]} ignored SIGINT; SIGTERM" >&2
      kill -TERM "${PIDS[i]}" 2>/dev/null || true
      deadline=$((SECONDS + 5))
      while kill -0 "${PIDS[i]}" 2>/dev/null && [ $SECONDS -lt $deadline ]; do sleep 0.1; done
      kill -KILL "${PIDS[i]}" 2>/dev/null || true
    fi
    wait "${PIDS[i]}" 2>/dev/null || true
  done
  [ -n "$DOMAIN_HOLDER_PID" ] && kill "$DOMAIN_HOLDER_PID" 2>/dev/null || true
  exit "$code"
}
trap teardown EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

if [ -z "${ROS_DOMAIN_ID:-}" ]; then
  # Hold a free domain for the whole run (the same coordinator the tests use).
  exec {DOMAIN_FD}< <(exec python -u -c '
import os, sys, time, domain_coordinator
with domain_coordinator.domain_id() as d:
    print(d, flush=True)
    parent = os.getppid()
    while os.getppid() == parent:
        time.sleep(0.5)
')
  DOMAIN_HOLDER_PID=$!
  read -r ROS_DOMAIN_ID <&"$DOMAIN_FD"
  export ROS_DOMAIN_ID
fi

start() {  # start <name> <package> <executable> [ros args...]: ros2 run in the background
  local name=$1 pkg=$2 exe=$3
  shift 3
  ros2 run "$pkg" "$exe" --ros-args --params-file "$RUN/params.yaml" "$@" >"$RUN/logs/$name.log" 2>&1 &
  PIDS+=("$!") NAMES+=("$name")
}
wait_for_log() {  # wait_for_log <name> <pattern> <timeout s>: until the process logs the pattern
  local deadline=$((SECONDS + $3)) i j
  for j in "${!NAMES[@]}"; do [ "${NAMES[j]}" = "$1" ] && i=$j; done
  until grep -q -- "$2" "$RUN/logs/$1.log" 2>/dev/null; do
    if ! kill -0 "${PIDS[i]}" 2>/dev/null; then
      echo "run_scenario.sh: $1 exited during start-up; see $RUN/logs/$1.log" >&2; tail -5 "$RUN/logs/$1.log" >&2; exit 1
    fi
    [ $SECONDS -lt $deadline ] || { echo "run_scenario.sh: $1 not ready after $3 s ($RUN/logs/$1.log)" >&2; exit 1; }
    sleep 0.1
  done
}

run_step() {  # run_step <name> <timeout s> <command...>: a foreground step, killable by the teardown
  local name=$1 limit=$2 deadline i code=0
  shift 2
  "$@" >"$RUN/logs/$name.log" 2>&1 &
  PIDS+=("$!") NAMES+=("$name")
  local me=$((${#PIDS[@]} - 1))
  deadline=$((SECONDS + limit))
  while kill -0 "${PIDS[me]}" 2>/dev/null; do
    for i in "${!PIDS[@]}"; do
      if [ "$i" != "$me" ] && ! kill -0 "${PIDS[i]}" 2>/dev/null; then
        echo "run_scenario.sh: ${NAMES[i]} died during $name; see $RUN/logs/${NAMES[i]}.log" >&2
        tail -5 "$RUN/logs/${NAMES[i]}.log" >&2; exit 1
      fi
    done
    [ $SECONDS -lt $deadline ] || { echo "run_scenario.sh: $name did not finish within $limit s" >&2; exit 1; }
    sleep 0.1
  done
  wait "${PIDS[me]}" || code=$?
  unset 'PIDS[me]' 'NAMES[me]'
  PIDS=("${PIDS[@]}") NAMES=("${NAMES[@]}")
  cat "$RUN/logs/$name.log"
  [ "$code" = 0 ] || { echo "run_scenario.sh: $name failed (exit $code; $RUN/logs/$name.log)" >&2; exit 1; }
}

GIT=$(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo unknown)
cat >"$RUN/run.yaml" <<EOF
scenario: $SCENARIO
$([ "$TRACKING" = 1 ] && echo "controller: $CONTROLLER" || echo "planner: $CONTROLLER")
duration: $DURATION
started: "$(date -Iseconds)"
git_commit: $GIT$(git -C "$ROOT" diff --quiet HEAD 2>/dev/null || echo " (with local changes)")
ros_domain_id: $ROS_DOMAIN_ID
command: "scripts/run_scenario.sh $SCENARIO $CONTROLLER --duration $DURATION"
params: params.yaml
bag: bag
EOF
if [ "$TRACKING" = 1 ]; then
  echo "run_scenario.sh: $SCENARIO with the $CONTROLLER controller, $DURATION s sim time$([ "$DURATION" = 0.0 ] && echo " (= from the plan)"), domain $ROS_DOMAIN_ID -> $RUN"
else
  echo "run_scenario.sh: $SCENARIO, planning with $CONTROLLER, domain $ROS_DOMAIN_ID -> $RUN"
fi

start recorder usv_sim_pkg recorder -p "output:=$RUN/bag"
wait_for_log recorder "recording all topics\|recording \[" 60
if has_node map_loader; then start map_loader usv_planner_pkg map_loader; wait_for_log map_loader "/map: " 120; fi
if has_node planner; then start planner usv_planner_pkg planner; fi
if [ "$PLANNING" = 1 ]; then
  wait_for_log planner "/map: " 120           # the planner has converted the chart
  PLAN_ARGS=(--params "$RUN/params.yaml" --out "$RUN/plan.yaml")
  [ "$TRACKING" = 1 ] || PLAN_ARGS+=(--planner "$CONTROLLER")
  run_step plan_request 600 python "$ROOT/scripts/plan_request.py" "${PLAN_ARGS[@]}"
  wait_for_log recorder "recording /usv/reference_path " 60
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
  wait_for_log recorder "recording /planner/tree " 60
  sleep 1  # the recorder flushes at least every flush_period (<= 0.2 s); let the last latched messages land
  for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do
    kill -INT "${PIDS[i]}" 2>/dev/null || true
    code=0; wait "${PIDS[i]}" || code=$?
    [ "$code" = 0 ] || { echo "run_scenario.sh: ${NAMES[i]} exited $code (see $RUN/logs/${NAMES[i]}.log)" >&2; exit 1; }
  done
  PIDS=() NAMES=()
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
if has_node fault_injector; then start fault_injector usv_sim_pkg fault_injector; wait_for_log fault_injector "scheduled fault" 60; fi
start plant usv_sim_pkg plant_simulator -p "max_sim_time:=$DURATION"
PLANT=$((${#PIDS[@]} - 1))
wait_for_log plant "plant: control_period" 60
# With a chart, collision checking must cover the run from t = 0: the plant has to hold the latched
# /map (a large message; under load it can take seconds) before the controller makes it step.
if has_node map_loader; then wait_for_log plant "collision checking against" 120; fi
# The plant waits for the first command (republishing its odometry); the controller answers only
# once the recorder listens to its outputs (min_subscribers). Start it once the recorder records
# the plant's topics, so the bag holds the run from t = 0.
for topic in /clock /usv/odom /usv/thrust_actual; do wait_for_log recorder "recording $topic " 60; done
start controller usv_control_pkg controller -p "mode:=$CONTROLLER"
wait_for_log controller "controller (" 60

# Lock-step runs much faster than real time; a wall-clock cap guards against a hung graph.
LIMIT=$(python -c "import sys; print(int(120 + 2 * float(sys.argv[1])))" "$DURATION")
T0=$SECONDS
while kill -0 "${PIDS[PLANT]}" 2>/dev/null; do
  for i in "${!PIDS[@]}"; do
    if [ "$i" != "$PLANT" ] && ! kill -0 "${PIDS[i]}" 2>/dev/null; then
      echo "run_scenario.sh: ${NAMES[i]} died during the run; see $RUN/logs/${NAMES[i]}.log" >&2
      tail -5 "$RUN/logs/${NAMES[i]}.log" >&2; exit 1
    fi
  done
  [ $((SECONDS - T0)) -lt "$LIMIT" ] || { echo "run_scenario.sh: the plant did not finish within $LIMIT s wall" >&2; exit 1; }
  sleep 0.2
done
PLANT_CODE=0
wait "${PIDS[PLANT]}" || PLANT_CODE=$?
[ "$PLANT_CODE" = 0 ] || { echo "run_scenario.sh: plant_simulator exited $PLANT_CODE; see $RUN/logs/plant.log" >&2; exit 1; }
WALL=$((SECONDS - T0))

# Stop the others (reverse order) so the recorder closes the bag last.
for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do
  [ "$i" = "$PLANT" ] && continue
  kill -INT "${PIDS[i]}" 2>/dev/null || true
  code=0; wait "${PIDS[i]}" || code=$?
  [ "$code" = 0 ] || echo "run_scenario.sh: ${NAMES[i]} exited $code (see $RUN/logs/${NAMES[i]}.log)" >&2
done
PIDS=() NAMES=()
grep -q "bag closed" "$RUN/logs/recorder.log" || { echo "run_scenario.sh: the recorder did not close the bag" >&2; exit 1; }
echo "wall_seconds: $WALL" >>"$RUN/run.yaml"
echo "run_scenario.sh: done in ${WALL} s wall; bag: $RUN/bag"
if [ "$METRICS" = 1 ]; then
  python "$ROOT/scripts/scenario_metrics.py" "$RUN"
fi
