# Helpers of the system tests. Every process a test starts is recorded and ended by
# its pid when the test exits; every wait is bounded.
set -euo pipefail
TWIN_BIN="${TWIN_BIN:?TWIN_BIN must name the folder of the binaries}"
export TWIN_LOG_LEVEL="${TWIN_LOG_LEVEL:-warn}"
_pids=()
_cleanup() {
  local p alive=0
  for p in "${_pids[@]:-}"; do [ -n "$p" ] && kill "$p" 2>/dev/null && alive=1 || true; done
  # A child that ignores SIGTERM (hung) would hold the test's output open: end it.
  if [ "$alive" = 1 ]; then
    sleep 1
    for p in "${_pids[@]:-}"; do
      if [ -n "$p" ] && kill -0 "$p" 2>/dev/null; then
        echo "cleanup: pid $p still running after SIGTERM; SIGKILL" >&2
        kill -9 "$p" 2>/dev/null || true
      fi
    done
  fi
}
trap _cleanup EXIT

fail() { echo "FAIL: $*" >&2; exit 1; }

# start_bg NAME CMD...: runs CMD in the background, stores its own pid in $NAME (so a
# signal sent to $NAME reaches the program itself), with a watchdog that ends it after
# 600 s at the latest.
start_bg() {
  local __var=$1; shift
  "$@" &
  local pid=$!
  bash -c 'sleep 600 & s=$!; trap "kill $s; exit" TERM; wait $s; kill '"$pid"' 2>/dev/null' >/dev/null 2>&1 &
  _pids+=("$pid" "$!")
  printf -v "$__var" '%s' "$pid"
}

# wait_bounded PID SECONDS WHAT: waits for a child to exit, failing the test if it does not
# within SECONDS; returns the child's exit status.
wait_bounded() {
  local pid=$1 secs=$2 what=$3 i
  for ((i = 0; i < secs * 10; i++)); do
    kill -0 "$pid" 2>/dev/null || { wait "$pid"; return $?; }
    sleep 0.1
  done
  fail "$what (pid $pid) still running after ${secs} s"
}

# json FILE JQ_EXPR: prints the value.
json() { jq -r "$2" "$1"; }

# summary FILE EXPR: a value of a JSON summary by a Python expression on j (python3 is in
# every Debian; jq's paths cannot take keys with dots, like chassis_rmse's).
summary() { python3 -c "import json,sys; j=json.load(open(sys.argv[1])); print($2)" "$1"; }
# below WHAT A B: fails unless A < B (numbers)
below() { awk -v a="$2" -v b="$3" 'BEGIN { exit !(a < b) }' || fail "$1: $2 is not below $3"; }
# times A F: A * F
times() { awk -v a="$1" -v f="$2" 'BEGIN { print a * f }'; }

# expect_eq WHAT ACTUAL EXPECTED
expect_eq() { [ "$2" = "$3" ] || fail "$1: got '$2', expected '$3'"; }
# run_expect STATUS LOG CMD...: runs CMD (at most RUN_TIMEOUT s, default 120), output in
# LOG (and shown), and checks its exit status
run_expect() {
  local want=$1 log=$2 rc=0
  shift 2
  timeout "${RUN_TIMEOUT:-120}" "$@" > "$log" 2>&1 || rc=$?
  cat "$log"
  expect_eq "exit status of $*" "$rc" "$want"
}

# record_session OUT.mcap INGEST_ARGS...: one leg of ingest -> record; leaves
# OUT.mcap, OUT.record.json and OUT.ingest.json.
record_session() {
  local out=$1; shift
  local rec
  start_bg rec "$TWIN_BIN/twin-record" --out "$out" --exit-on-end --summary-json "$out.record.json"
  timeout 600 "$TWIN_BIN/twin-ingest" "$@" --wait-subscribers 1 --wait-timeout 30 --summary-json "$out.ingest.json" \
    > "$out.ingest.log" 2>&1 || { cat "$out.ingest.log"; fail "twin-ingest $* exited $?"; }
  wait "$rec" || fail "twin-record exited $?"
}
