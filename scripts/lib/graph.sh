# Process management for scripts that run the node graph as `ros2 run` processes (source me).
#
#   source "$ROOT/scripts/lib/graph.sh"
#   graph_setup RUN_DIR                 # set-up + env, LOCALHOST discovery, a ROS_DOMAIN_ID, RUN_DIR/logs, traps
#   graph_start NAME PKG EXE [ARGS...]  # `ros2 run PKG EXE ARGS...` in the background, log RUN_DIR/logs/NAME.log
#   graph_start_cmd NAME CMD [ARGS...]  # any other command (a helper script), same bookkeeping
#   graph_wait_log NAME REGEX TIMEOUT   # until NAME's log matches (fails if NAME dies or TIMEOUT s pass)
#   graph_wait_exit NAME LIMIT          # until NAME exits by itself (fails if it exits non-zero, if any
#                                       # other process dies first, or after LIMIT wall s)
#   graph_stop                          # SIGINT every process, last started first (then SIGTERM, SIGKILL);
#                                       # returns 1 if any exited non-zero. Also run on exit, Ctrl-C, SIGTERM.
#
# ROS_DOMAIN_ID: the caller's if set, else a free one from domain_coordinator, held by a helper
# process until the script ends (the same coordinator the tests use).
# Failures print a message naming the process and the tail of its log, then exit non-zero; the
# EXIT trap tears the whole graph down, so no process outlives the script.

GRAPH_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
GRAPH_PIDS=() GRAPH_NAMES=()
GRAPH_RUN="" GRAPH_DOMAIN_HOLDER=""
GRAPH_STOP_TIMEOUT=${GRAPH_STOP_TIMEOUT:-15}   # s a process gets after SIGINT before SIGTERM
GRAPH_PROG=${GRAPH_PROG:-$(basename "$0")}

graph_log() { echo "$GRAPH_PROG: $*" >&2; }

graph_fail() {  # graph_fail MESSAGE [NAME]: report (with NAME's log tail) and exit 1 (the trap tears down)
  graph_log "$1"
  if [ -n "${2:-}" ] && [ -f "$GRAPH_RUN/logs/$2.log" ]; then
    graph_log "last lines of $GRAPH_RUN/logs/$2.log:"
    tail -n 8 "$GRAPH_RUN/logs/$2.log" | sed 's/^/    /' >&2
  fi
  exit 1
}

graph_setup() {  # graph_setup RUN_DIR
  GRAPH_RUN=$1
  export GRAPH_RUN  # helper commands may write next to the logs
  export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
  "$GRAPH_ROOT/scripts/setup.sh" >/dev/null || { graph_log "scripts/setup.sh failed"; exit 1; }
  set +u; source "$GRAPH_ROOT/scripts/env.sh"; set -u
  export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
  if [ -e "$GRAPH_RUN" ] && [ -n "$(ls -A "$GRAPH_RUN" 2>/dev/null)" ]; then
    graph_log "$GRAPH_RUN exists and is not empty; refusing to overwrite a run"; exit 2
  fi
  mkdir -p "$GRAPH_RUN/logs"
  trap graph_on_exit EXIT
  trap 'exit 130' INT
  trap 'exit 143' TERM
  if [ -z "${ROS_DOMAIN_ID:-}" ]; then
    exec {GRAPH_DOMAIN_FD}< <(exec python -u -c '
import os, time, domain_coordinator
with domain_coordinator.domain_id() as d:
    print(d, flush=True)
    parent = os.getppid()
    while os.getppid() == parent:  # hold the domain while the script lives
        time.sleep(0.5)
')
    GRAPH_DOMAIN_HOLDER=$!
    read -r ROS_DOMAIN_ID <&"$GRAPH_DOMAIN_FD" || { graph_log "no free ROS_DOMAIN_ID"; exit 1; }
  fi
  export ROS_DOMAIN_ID
}

_graph_index() {  # index of NAME in GRAPH_NAMES (or nothing)
  local i
  for i in "${!GRAPH_NAMES[@]}"; do [ "${GRAPH_NAMES[i]}" = "$1" ] && { echo "$i"; return; }; done
}

graph_start_cmd() {  # graph_start_cmd NAME CMD [ARGS...]
  local name=$1
  shift
  [ -z "$(_graph_index "$name")" ] || graph_fail "a process named '$name' is already running"
  "$@" >"$GRAPH_RUN/logs/$name.log" 2>&1 &
  GRAPH_PIDS+=("$!") GRAPH_NAMES+=("$name")
}

graph_start() {  # graph_start NAME PKG EXE [ARGS...]
  local name=$1 pkg=$2 exe=$3
  shift 3
  graph_start_cmd "$name" ros2 run "$pkg" "$exe" "$@"
}

_graph_check_alive() {  # fail if any process other than $1 has exited
  local i
  for i in "${!GRAPH_PIDS[@]}"; do
    [ "${GRAPH_NAMES[i]}" = "${1:-}" ] && continue
    if ! kill -0 "${GRAPH_PIDS[i]}" 2>/dev/null; then
      local code=0
      wait "${GRAPH_PIDS[i]}" 2>/dev/null || code=$?
      graph_fail "${GRAPH_NAMES[i]} exited (code $code) while the graph was running" "${GRAPH_NAMES[i]}"
    fi
  done
}

graph_wait_log() {  # graph_wait_log NAME REGEX TIMEOUT
  local name=$1 regex=$2 deadline=$((SECONDS + $3))
  until grep -Eq -- "$regex" "$GRAPH_RUN/logs/$name.log" 2>/dev/null; do
    _graph_check_alive
    [ $SECONDS -lt $deadline ] || graph_fail "$name not ready after $3 s (waiting for /$regex/ in its log)" "$name"
    sleep 0.1
  done
}

graph_wait_exit() {  # graph_wait_exit NAME LIMIT
  local name=$1 limit=$2 i
  i=$(_graph_index "$name")
  [ -n "$i" ] || graph_fail "no process named '$name'"
  local deadline=$((SECONDS + limit))
  while kill -0 "${GRAPH_PIDS[i]}" 2>/dev/null; do
    _graph_check_alive "$name"
    [ $SECONDS -lt $deadline ] || graph_fail "$name did not finish within $limit s wall" "$name"
    sleep 0.2
  done
  local code=0
  wait "${GRAPH_PIDS[i]}" 2>/dev/null || code=$?
  [ "$code" = 0 ] || graph_fail "$name exited with code $code" "$name"
  unset 'GRAPH_PIDS[i]' 'GRAPH_NAMES[i]'
  GRAPH_PIDS=("${GRAPH_PIDS[@]}") GRAPH_NAMES=("${GRAPH_NAMES[@]}")
}

graph_stop() {  # stop every process, last started first; 1 if any exited non-zero
  local i status=0
  for ((i = ${#GRAPH_PIDS[@]} - 1; i >= 0; i--)); do
    local pid=${GRAPH_PIDS[i]} name=${GRAPH_NAMES[i]} code=0
    if kill -0 "$pid" 2>/dev/null; then
      kill -INT "$pid" 2>/dev/null || true
      local deadline=$((SECONDS + GRAPH_STOP_TIMEOUT))
      while kill -0 "$pid" 2>/dev/null && [ $SECONDS -lt $deadline ]; do sleep 0.1; done
      if kill -0 "$pid" 2>/dev/null; then
        graph_log "$name ignored SIGINT for $GRAPH_STOP_TIMEOUT s; SIGTERM"
        kill -TERM "$pid" 2>/dev/null || true
        deadline=$((SECONDS + 5))
        while kill -0 "$pid" 2>/dev/null && [ $SECONDS -lt $deadline ]; do sleep 0.1; done
        kill -0 "$pid" 2>/dev/null && { graph_log "$name ignored SIGTERM; SIGKILL"; kill -KILL "$pid" 2>/dev/null || true; }
      fi
    fi
    wait "$pid" 2>/dev/null || code=$?
    if [ "$code" != 0 ]; then
      graph_log "$name exited with code $code (log: $GRAPH_RUN/logs/$name.log)"
      status=1
    fi
  done
  GRAPH_PIDS=() GRAPH_NAMES=()
  return $status
}

graph_on_exit() {
  local code=$?
  trap - EXIT INT TERM
  graph_stop || true
  if [ -n "$GRAPH_DOMAIN_HOLDER" ]; then
    kill "$GRAPH_DOMAIN_HOLDER" 2>/dev/null || true
    wait "$GRAPH_DOMAIN_HOLDER" 2>/dev/null || true
  fi
  exit "$code"
}
