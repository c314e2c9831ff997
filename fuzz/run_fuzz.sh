#!/usr/bin/env bash
# Runs every libFuzzer target of BUILD_DIR (built with -DWHEELLEG_FUZZ=ON) for a bounded time.
#
#   fuzz/run_fuzz.sh BUILD_DIR [SECONDS_PER_TARGET=60] [PARALLEL=2]
#
# Each target first replays fuzz/regression/<target>/ (minimal reproducers of past findings),
# then fuzzes from the committed seeds fuzz/corpus/<target>/ (read only: new inputs go to a
# scratch corpus in BUILD_DIR/fuzz-work/<target>/). libFuzzer options: -max_total_time=SECONDS,
# -timeout=10 (a single input running longer is a hang), -rss_limit_mb=2048, leak detection on.
# Any crash, sanitizer report, leak, hang, out-of-memory or violated property fails the run; the
# input is saved as BUILD_DIR/fuzz-work/<target>/finding-* and the log is printed.
# Executions per target are written to BUILD_DIR/fuzz-stats.txt ("target execs seconds result").
set -uo pipefail
BUILD=${1:?usage: run_fuzz.sh BUILD_DIR [SECONDS] [PARALLEL]}
SECONDS_PER=${2:-60}
PARALLEL=${3:-2}
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
TARGETS=(dm_codec dji_codec lk_codec candump wit_imu robot_config)
WORK="$BUILD/fuzz-work"
rm -rf "$WORK"
mkdir -p "$WORK"

run_target() {  # $1 = target; writes $WORK/$1.log and $WORK/$1.result
  local t=$1 bin="$BUILD/fuzz/fuzz_$1" dir="$WORK/$1"
  mkdir -p "$dir/corpus"
  if [ ! -x "$bin" ]; then
    echo "$t 0 0 missing-binary" >"$WORK/$t.result"
    return
  fi
  local rc=0
  local reg="$HERE/regression/$t"
  if [ -d "$reg" ] && [ -n "$(ls -A "$reg" 2>/dev/null)" ]; then
    "$bin" -timeout=10 -rss_limit_mb=2048 "$reg"/* >"$dir/regression.log" 2>&1 || rc=$?
    if [ "$rc" != 0 ]; then
      echo "$t 0 0 regression-failed" >"$WORK/$t.result"
      cp "$dir/regression.log" "$WORK/$t.log"
      return
    fi
  fi
  "$bin" -max_total_time="$SECONDS_PER" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$dir/finding-" "$dir/corpus" "$HERE/corpus/$t" >"$WORK/$t.log" 2>&1 || rc=$?
  local execs
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$WORK/$t.log" | tail -1)
  local secs
  secs=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$WORK/$t.log" | tail -1)
  [ "$rc" = 0 ] && echo "$t ${execs:-0} $SECONDS_PER ok" >"$WORK/$t.result" ||
    echo "$t ${execs:-0} $SECONDS_PER finding(rc=$rc)" >"$WORK/$t.result"
}

running=0
for t in "${TARGETS[@]}"; do
  run_target "$t" &
  running=$((running + 1))
  if [ "$running" -ge "$PARALLEL" ]; then
    wait -n
    running=$((running - 1))
  fi
done
wait

status=0
stats="$BUILD/fuzz-stats.txt"
echo "# target execs seconds result  ($(date -u +%FT%TZ), $SECONDS_PER s per target, $PARALLEL at a time)" >"$stats"
for t in "${TARGETS[@]}"; do
  cat "$WORK/$t.result" >>"$stats"
  read -r _ _ _ result <"$WORK/$t.result"
  if [ "$result" != ok ]; then
    status=1
    echo "==== fuzz_$t: $result; log (tail):"
    grep -v "^#[0-9]" "$WORK/$t.log" | tail -60
    ls "$WORK/$t"/finding-* 2>/dev/null
  fi
done
cat "$stats"
exit "$status"
