#!/usr/bin/env bash
# The main job, end to end: sets up what fluidbed needs (Debian packages), builds, runs the demo bed on 2 ranks
# (cases/demo.yaml: simulation -> parallel HDF5 snapshots + XDMF), analyses its solids mixing with
# fluidbed-mixing (M(t), the damped-oscillator fit, t95, the porosity PDF) and draws the charts (PNG).
#   usage: tools/run-demo.sh [extra fluidbed options, e.g. -run_time 3]
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
OUT=${OUT:-out/demo}
RANKS=${RANKS:-2}
rm -rf "$OUT"
echo "== fluidbed: the demo bed on $RANKS ranks (cases/demo.yaml) -> $OUT"
mpiexec -n "$RANKS" build/bin/fluidbed -case cases/demo.yaml -output_dir "$OUT" "$@"
echo "== fluidbed-mixing: solids mixing and porosity of $OUT"
# a 2.5 s run: six 1-s windows every 0.2 s from 0.5 s (the bed mixes in t95 ~ 0.4-0.8 s, so a window must be
# about twice that to measure it rather than extrapolate; the earliest windows, still in the start-up, may
# extrapolate in x and are then reported as such and left out of the mean), the two directions that span the bed
# (y is 5 particles deep in this quasi-2D column)
mpiexec -n "$RANKS" build/bin/fluidbed-mixing -run "$OUT" -mixing_out "$OUT/analysis" -mixing_window_start 0.5 \
  -mixing_window_length 1.0 -mixing_window_stride 0.2 -mixing_directions x,z
echo
echo "Done. Open $OUT/particles.xmf and $OUT/gas.xmf in ParaView; the charts and tables are in $OUT/analysis:"
ls -1 "$OUT/analysis" | sed 's/^/  /'
