#!/usr/bin/env bash
# The main job: the S5 mission end to end for both controllers, then the report.
#
#   scripts/run_mission.sh [--duration S] [--out DIR] [--controllers "traditional rbf_ftc"]
#                          [--live] [--live-port P] [--fault-source announced|estimated]
#
# 1. Sets up if needed (scripts/setup.sh: venv, ROS 2 Jazzy wheels, colcon build; quick when done).
# 2. For each controller (default: traditional, then rbf_ftc) runs scripts/run_scenario.sh s5:
#    map_loader (Homer harbour chart) -> planner (/plan_path, kinodynamic RRT*-smart, the same
#    seed, hence the same path, in both runs) -> plant_simulator + controller + fault_injector
#    (lambda = 0.5 on the left thruster part-way, config/s5.yaml), the recorder recording it all.
#    --duration S cuts the tracking to S s of sim time (default: the whole planned path).
#    --live: each run also starts foxglove_bridge; open Foxglove on the printed URL
#    (ws://127.0.0.1:8765; --live-port P: another port, 0 = any free one) with
#    config/foxglove/usv.json to watch it.
#    --fault-source estimated has the controllers take the fault estimator's faults (run_scenario.sh).
#    While a run goes: "controller i/n (name): sim t / T s, real-time factor, ETA" (in place on a
#    terminal, plain lines otherwise).
# 3. scripts/report.py on both runs: figures, metrics.json, summary.md.
# Output: runs/s5-<controller>-<YYYYmmdd-HHMMSS>/ (bag/, logs/, params.yaml, plan.yaml, run.yaml)
# and runs/s5-report-<YYYYmmdd-HHMMSS>/; with --out DIR: DIR/s5-<controller>/ and DIR/report/.
# Ctrl-C or SIGTERM stops the running scenario (its graph is torn down) and exits 130 / 143; a
# failed run stops the mission with exit 1 (no report of a partial mission).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST

DURATION="" OUT="" CONTROLLERS="traditional rbf_ftc" LIVE=() FAULT_SOURCE=announced
while [ $# -gt 0 ]; do
  case $1 in
    --duration) DURATION=${2:?--duration needs seconds}; shift 2;;
    --out) OUT=${2:?--out needs a directory}; shift 2;;
    --controllers) CONTROLLERS=${2:?--controllers needs a list}; shift 2;;
    --live) LIVE=(--live); shift;;
    --live-port) LIVE=(--live-port "${2:?--live-port needs a port}"); shift 2;;
    --fault-source) FAULT_SOURCE=${2:?--fault-source needs announced or estimated}; shift 2;;
    -h|--help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0;;
    *) echo "run_mission.sh: unknown argument '$1' (see --help)" >&2; exit 2;;
  esac
done
if [ -n "$DURATION" ]; then
  python3 -c "import sys, math; d = float(sys.argv[1]); sys.exit(not (math.isfinite(d) and d > 0))" "$DURATION" \
    2>/dev/null || { echo "run_mission.sh: --duration must be a positive number of seconds" >&2; exit 2; }
fi
case $FAULT_SOURCE in announced|estimated) ;; *)
  echo "run_mission.sh: --fault-source takes announced or estimated; got '$FAULT_SOURCE'" >&2; exit 2;; esac
for c in $CONTROLLERS; do
  case $c in traditional|ftc|rbf|rbf_ftc) ;; *)
    echo "run_mission.sh: --controllers takes traditional, ftc, rbf, rbf_ftc; got '$c'" >&2; exit 2;; esac
done
STAMP=$(date +%Y%m%d-%H%M%S)
if [ -n "$OUT" ]; then
  if [ -e "$OUT" ] && [ -n "$(ls -A "$OUT" 2>/dev/null)" ]; then
    echo "run_mission.sh: $OUT exists and is not empty; refusing to overwrite a mission" >&2; exit 2
  fi
  run_dir() { echo "$OUT/s5-$1"; }
  REPORT=$OUT/report
else
  run_dir() { echo "$ROOT/runs/s5-$1-$STAMP"; }
  REPORT=$ROOT/runs/s5-report-$STAMP
fi

T0=$SECONDS
echo "run_mission.sh: set-up (scripts/setup.sh; a fresh clone takes a few minutes, later runs < 1 s)"
"$ROOT/scripts/setup.sh" 2>&1 | sed 's/^/  /' || { echo "run_mission.sh: scripts/setup.sh failed" >&2; exit 1; }
set +u; source "$ROOT/scripts/env.sh"; set -u
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST

CHILD=""
on_signal() {  # forward to the running scenario (it tears its graph down), then leave
  trap - INT TERM
  if [ -n "$CHILD" ] && kill -0 "$CHILD" 2>/dev/null; then
    kill -TERM "$CHILD" 2>/dev/null || true
    wait "$CHILD" 2>/dev/null || true
  fi
  exit "$1"
}
trap 'on_signal 130' INT
trap 'on_signal 143' TERM

RUNS=()
COUNT=$(wc -w <<<"$CONTROLLERS") INDEX=0
for c in $CONTROLLERS; do
  INDEX=$((INDEX + 1))
  dir=$(run_dir "$c")
  args=(s5 "$c" --out "$dir" --no-metrics --fault-source "$FAULT_SOURCE" "${LIVE[@]}")
  [ -z "$DURATION" ] || args+=(--duration "$DURATION")
  echo "run_mission.sh: controller $INDEX of $COUNT: S5 with the $c controller -> $dir"
  USV_PROGRESS_LABEL="controller $INDEX/$COUNT ($c): " "$ROOT/scripts/run_scenario.sh" "${args[@]}" &
  CHILD=$!
  code=0; wait "$CHILD" || code=$?
  CHILD=""
  [ "$code" = 0 ] || { echo "run_mission.sh: the $c run failed (exit $code); see $dir/logs/" >&2; exit 1; }
  RUNS+=("$dir")
done

echo "run_mission.sh: report -> $REPORT"
python "$ROOT/scripts/report.py" "${RUNS[@]}" --out "$REPORT" || { echo "run_mission.sh: the report failed" >&2; exit 1; }
python - "$REPORT/metrics.json" <<'EOF'
import json, sys
m = json.load(open(sys.argv[1]))
fmt = lambda v, s=".2f": "-" if v is None else format(v, s)
print(f"  {'controller':12s} {'collisions':>10s} {'min clear. m':>12s} {'max e_ct after m':>16s} {'goal reached':>12s} {'time to goal s':>14s}")
for r in m["runs"]:
    print(f"  {r['label']:12s} {fmt(r.get('collisions'), 'd'):>10s} {fmt(r.get('min_clearance_m')):>12s} "
          f"{fmt(r.get('max_ct_after_m'), '.3f'):>16s} {str(r.get('goal_reached')):>12s} {fmt(r.get('time_to_goal_s'), '.0f'):>14s}")
EOF
echo "run_mission.sh: done in $((SECONDS - T0)) s wall"
for d in "${RUNS[@]}"; do echo "  bag:    $d/bag"; done
echo "  report: $REPORT/summary.md (figures and metrics.json beside it)"
