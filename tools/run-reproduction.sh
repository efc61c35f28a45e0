#!/usr/bin/env bash
# The reduced reproduction of the seed study (docs/reproduction.md): the five scaled cases (1, 2, 4, 8, 16 bar,
# cases/scaled_*.yaml) one after the other, then fluidbed-mixing over all five (t95 against pressure, M(t) at
# 1 bar, porosity PDFs). Hours on 2 cores: run it in the background; a stopped run continues where it stopped
# (each case restarts from its newest checkpoint).   usage: tools/run-reproduction.sh [RANKS]
set -uo pipefail
cd "$(dirname "$0")/.."
RANKS=${1:-2}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
mkdir -p out/reproduction
runs=()
for bar in 01 02 04 08 16; do
  out=out/scaled_${bar}bar
  runs+=(-run "$out")
  if [ -f "$out/done" ]; then echo "scaled ${bar} bar: done before"; continue; fi
  restart=()
  [ -f "$out/checkpoint.latest" ] && restart=(-restart "$out")
  echo "== scaled ${bar} bar -> $out ($(date))"
  mpiexec -n "$RANKS" build/bin/fluidbed -case cases/scaled_${bar}bar.yaml -output_dir "$out" "${restart[@]}" \
    > "$out.log" 2>&1 && touch "$out/done"
  tail -3 "$out.log"
done
mpiexec -n "$RANKS" build/bin/fluidbed-mixing "${runs[@]}" -mixing_out out/reproduction -mixing_window_start 1 \
  -mixing_window_length 2 -mixing_window_stride 1 -mixing_directions x,y,z
echo "reproduction finished $(date): out/reproduction"
