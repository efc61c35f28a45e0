#!/usr/bin/env bash
# A series of long runs, one case after the other, each resumable: a case whose output directory holds a
# checkpoint continues from it (-restart), a finished case (its 'done' marker) is skipped. Stop it at any time
# with `tools/run-series.sh --pause OUT_ROOT` (SIGTERM to its ranks: each writes a checkpoint and stops, and the
# series stops with it); run the same command again, in this session or the next, to go on where it stopped.
#
#   usage: tools/run-series.sh [--ranks N] [--out OUT_ROOT] [--bin FLUIDBED] [--nice N] CASE.yaml [CASE.yaml ...]
#          tools/run-series.sh --pause OUT_ROOT          (checkpoint and stop the running case of that series)
#          tools/run-series.sh --status OUT_ROOT         (one line per case: done, stopped at t, or not started)
#   Each case runs in OUT_ROOT/<case file name without .yaml>, its log in OUT_ROOT/<name>.log (appended).
#   Extra fluidbed options for every case: FLUIDBED_OPTS="-run_progress_interval 60".
#   --bin: run a copy of the executable (default: build/bin/fluidbed copied to OUT_ROOT/bin/ at the first start, so
#   a rebuild of the tree during the series cannot swap the binary under a running case).
set -uo pipefail
cd "$(dirname "$0")/.."
RANKS=2 OUT=out/series BIN="" NICE=0
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1

case_name() { basename "$1" .yaml; }
finished() { # the log's start-up line names the end time; the summary line the time reached
  local log=$1 want got
  want=$(grep -o 'DEM steps to t = [0-9.eE+-]*' "$log" 2>/dev/null | tail -1 | awk '{print $NF}')
  got=$(grep -o '^done: [0-9]* steps, t = [0-9.eE+-]*' "$log" 2>/dev/null | tail -1 | awk '{print $NF}')
  [ -n "$want" ] && [ -n "$got" ] && awk -v a="$got" -v b="$want" 'BEGIN{exit !(a >= b * (1 - 1e-9))}'
}

# The ranks (command name fluidbed) whose command line writes under the directory $1: a signal to mpiexec itself
# may kill the job unsaved, so --pause signals these; --status asks them per case.
ranks_under() {
  for p in $(pgrep -x fluidbed || true); do
    tr '\0' ' ' < /proc/$p/cmdline 2>/dev/null | grep -q -- "-output_dir ${1%/}/" && echo "$p"
  done
  return 0
}
if [ "${1:-}" = "--pause" ]; then
  root=${2:?usage: tools/run-series.sh --pause OUT_ROOT}
  touch "$root/pause"
  pids=$(ranks_under "$root")
  [ -n "$pids" ] && kill -TERM $pids && echo "sent SIGTERM to $(echo $pids | wc -w) ranks; they checkpoint and stop"
  [ -z "$pids" ] && echo "no run of $root is going"
  exit 0
fi
if [ "${1:-}" = "--status" ]; then
  root=${2:?usage: tools/run-series.sh --status OUT_ROOT}
  for d in "$root"/*/; do
    n=$(basename "$d"); [ "$n" = bin ] && continue
    [ -f "$root/$n.log" ] || continue # a case has its log beside it; an analysis directory has none
    running=$(ranks_under "$d")  # a rank of this case alive
    where=$(grep -o 't %*[0-9.]* s ([ 0-9.]* %)' "$root/$n.log" 2>/dev/null | tail -1)
    if [ -f "$d/done" ]; then echo "$n: done"
    elif [ -n "$running" ]; then echo "$n: running, ${where:-starting}"
    elif [ -f "$d/checkpoint.latest" ]; then
      echo "$n: stopped, $where"
    else echo "$n: not started"; fi
  done
  exit 0
fi

cases=()
while [ $# -gt 0 ]; do
  case "$1" in
    --ranks) RANKS=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --bin) BIN=$2; shift 2 ;;
    --nice) NICE=$2; shift 2 ;;
    -h|--help) sed -n 2,14p "$0"; exit 0 ;;
    -*) echo "run-series: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) [ -f "$1" ] || { echo "run-series: no case file $1" >&2; exit 2; }; cases+=("$1"); shift ;;
  esac
done
[ ${#cases[@]} -gt 0 ] || { echo "run-series: give at least one case file (see --help)" >&2; exit 2; }
mkdir -p "$OUT/bin"
rm -f "$OUT/pause"
if [ -z "$BIN" ]; then
  [ -x build/bin/fluidbed ] || bash tools/setup.sh >/dev/null
  BIN="$OUT/bin/fluidbed"
  [ -x "$BIN" ] || cp build/bin/fluidbed "$BIN"
fi

for c in "${cases[@]}"; do
  name=$(case_name "$c") dir="$OUT/$name" log="$OUT/$name.log"
  if [ -f "$dir/done" ]; then echo "$name: done before"; continue; fi
  mkdir -p "$dir"
  restart=()
  [ -f "$dir/checkpoint.latest" ] && restart=(-restart "$dir")
  echo "== $name -> $dir ($(date -u +%FT%TZ))${restart:+, continuing from its checkpoint}" | tee -a "$log"
  # shellcheck disable=SC2086
  nice -n "$NICE" mpiexec -n "$RANKS" "$BIN" -case "$c" -output_dir "$dir/" "${restart[@]}" ${FLUIDBED_OPTS:-} >> "$log" 2>&1
  status=$?
  if [ $status -eq 0 ] && finished "$log"; then
    touch "$dir/done"; echo "$name: finished ($(date -u +%FT%TZ))"
  elif [ -f "$OUT/pause" ]; then
    echo "$name: paused at its checkpoint; run the same command again to go on"; exit 0
  else
    echo "$name: stopped (exit status $status) before its end; see $log"; exit 1
  fi
done
echo "series finished: $OUT"
