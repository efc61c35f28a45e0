#!/bin/bash
# One scaling point on this machine, without a batch system (jobscripts/submit.sh --scheduler local): runs the
# SLURM job script directly with FB_LAUNCH="mpiexec -n FB_NP /usr/bin/time ...", and appends to FB_OUT/fluidbed.log
# what the machine did meanwhile, so that collect.sh can tell a clean measurement from a disturbed one:
#   rank-cpu: U user S sys E wall     one line per rank (CPU share = (U + S) / E)
#   local-load: other X cores ...     the machine's busy time less our ranks' CPU time, over the wall time
# Environment: as jobscripts/slurm/fluidbed.sbatch, plus FB_NP (ranks) and FB_MPIEXEC (default "mpiexec").
set -u
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
: "${FB_OUT:?}" "${FB_NP:?}"
mkdir -p "$FB_OUT"
busy() { awk '/^cpu / { print $2 + $3 + $4 + $7 + $8 + $9 }' /proc/stat 2>/dev/null || echo 0; }
tck=$(getconf CLK_TCK 2>/dev/null || echo 100)
ncpu=$(getconf _NPROCESSORS_ONLN 2>/dev/null || echo 1)
export FB_TIME_FILE="$FB_OUT/rank-cpu.txt"
rm -f "$FB_TIME_FILE"
b0=$(busy) t0=$(date +%s.%N)
FB_LAUNCH="${FB_MPIEXEC:-mpiexec} -n $FB_NP bash $here/timed.sh" bash "$here/../slurm/fluidbed.sbatch"
rc=$?
b1=$(busy) t1=$(date +%s.%N)
if [ -e "$FB_OUT/rank-cpu.txt" ]; then cat "$FB_OUT/rank-cpu.txt" >> "$FB_OUT/fluidbed.log"; fi
ours=$(awk '/^rank-cpu:/ { s += $2 + $4 } END { print s + 0 }' "$FB_OUT/rank-cpu.txt" 2>/dev/null || echo 0)
awk -v b0="$b0" -v b1="$b1" -v t0="$t0" -v t1="$t1" -v tck="$tck" -v ours="$ours" -v n="$ncpu" 'BEGIN {
  w = t1 - t0; if (w <= 0) w = 1; busy = (b1 - b0) / tck
  printf "local-load: other %.2f cores during the run (machine busy %.2f of %d cores, ours %.2f) over %.1f s\n",
         (busy - ours) / w, busy / w, n, ours / w, w }' >> "$FB_OUT/fluidbed.log"
exit $rc
