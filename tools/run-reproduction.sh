#!/usr/bin/env bash
# The reproduction of the seed study (docs/reproduction.md): the five pressures of one series run one after the
# other by tools/run-series.sh (resumable: a stopped case continues from its newest checkpoint, a finished one is
# skipped; `tools/run-series.sh --pause OUT_ROOT` checkpoints and stops), then fluidbed-mixing over all five:
# t95 against pressure with its fit status, M(t), porosity PDFs, bubbles, pressure spectra and the paper's pictures.
#
#   usage: tools/run-reproduction.sh [--series scaled|medium] [--ranks N] [--out OUT_ROOT] [--nice N] [--analyse-only]
#                                    [--all-windows]
#   scaled (default): cases/scaled_*bar.yaml, 5 s each (tens of minutes per case on 2 cores), windows 1-3, 2-4, 3-5 s
#   medium:           cases/medium_*bar.yaml, 10 s each (hours per case), the paper's eight windows 1-3 ... 8-10 s
#   --all-windows:    2-s windows every second from 1 s to the runs' end (runs continued past 10 s: 18 at 20 s)
#   OUT_ROOT defaults to out/<series>; the analysis goes to OUT_ROOT/analysis. The cases run 1, 16, 4, 2, 8 bar,
#   so that a series stopped early has the ends of the pressure range first.
set -uo pipefail
cd "$(dirname "$0")/.."
SERIES=scaled RANKS=2 OUT="" NICE=0 ANALYSE_ONLY=0 ALL_WINDOWS=0
while [ $# -gt 0 ]; do
  case "$1" in
    --series) SERIES=$2; shift 2 ;;
    --ranks) RANKS=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --nice) NICE=$2; shift 2 ;;
    --analyse-only) ANALYSE_ONLY=1; shift ;;
    --all-windows) ALL_WINDOWS=1; shift ;;
    [0-9]*) RANKS=$1; shift ;;  # the older form: tools/run-reproduction.sh RANKS
    -h|--help) sed -n 2,13p "$0"; exit 0 ;;
    *) echo "run-reproduction: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
case "$SERIES" in
  scaled) windows=(-mixing_window_start 1 -mixing_window_length 2 -mixing_window_stride 1) ;;
  medium) windows=() ;;  # the tool's defaults are the paper's: 2-s windows from 1 s, a second apart, eight of them
  *) echo "run-reproduction: --series is scaled or medium, not '$SERIES'" >&2; exit 2 ;;
esac
# every window that fits, a second apart (the tool's default stops at eight)
[ $ALL_WINDOWS -eq 1 ] && windows=(-mixing_window_start 1 -mixing_window_stride 1 -mixing_window_length 2)
OUT=${OUT:-out/$SERIES}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1

cases=() runs=()
for bar in 01 16 04 02 08; do
  cases+=("cases/${SERIES}_${bar}bar.yaml")
done
for bar in 01 02 04 08 16; do
  runs+=(-run "$OUT/${SERIES}_${bar}bar")
done
if [ $ANALYSE_ONLY -eq 0 ]; then
  tools/run-series.sh --out "$OUT" --ranks "$RANKS" --nice "$NICE" "${cases[@]}" || exit $?
  [ -f "$OUT/pause" ] && exit 0  # paused: the analysis waits for the series to finish
fi
for r in "${runs[@]}"; do
  [ "$r" = -run ] || [ -f "$r/done" ] || { echo "run-reproduction: $r has not finished; run without --analyse-only" >&2; exit 1; }
done
mpiexec -n "$RANKS" build/bin/fluidbed-mixing "${runs[@]}" -mixing_out "$OUT/analysis" "${windows[@]}" \
  -mixing_directions x,y,z || exit $?
echo "reproduction finished $(date -u +%FT%TZ): $OUT/analysis"
