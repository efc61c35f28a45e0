#!/bin/bash
# One fluidbed job under SLURM: a link of a restart chain (seed cases) or one point of a scaling study.
# Submitted by jobscripts/submit.sh, which sets the resources on the sbatch command line and passes:
#   FB_CASE   case file                       FB_OUT   output directory (checkpoints, fluidbed.log)
#   FB_OPTS   extra fluidbed options          FB_BIN   fluidbed executable (default build/bin/fluidbed)
#   FB_LAUNCH MPI launcher (default srun)     FB_SRC   the fluidbed source tree (working directory)
# Restart chain: when FB_OUT holds a checkpoint the run continues from it (-restart FB_OUT); FB_OUT/FINISHED,
# written when a run ends without having been signalled, makes every later link exit at once.
# Before the limit: SLURM sends SIGUSR1 to this shell 300 s early (--signal=B:USR1@300); it is forwarded to the
# launcher, fluidbed writes a checkpoint and stops cleanly (docs/output.md), and the next link takes over.
#SBATCH --job-name=fluidbed
#SBATCH --signal=B:USR1@300
#SBATCH --output=%x-%j.out
#SBATCH --open-mode=append
set -u
cd "${FB_SRC:-${SLURM_SUBMIT_DIR:-.}}"
: "${FB_CASE:?FB_CASE (the case file) is not set: submit through jobscripts/submit.sh}"
: "${FB_OUT:?FB_OUT (the output directory) is not set: submit through jobscripts/submit.sh}"
BIN=${FB_BIN:-build/bin/fluidbed}
LAUNCH=${FB_LAUNCH-srun} # empty: run the binary directly (tests, interactive nodes)
mkdir -p "$FB_OUT"
log="$FB_OUT/fluidbed.log"
if [ -e "$FB_OUT/FINISHED" ]; then
  echo "fluidbed: $FB_OUT is finished ($(cat "$FB_OUT/FINISHED")); nothing to do"
  exit 0
fi
restart=()
if [ -e "$FB_OUT/checkpoint.latest" ]; then restart=(-restart "$FB_OUT"); fi
echo "=== job ${SLURM_JOB_ID:-?} on ${SLURM_NTASKS:-?} tasks, $(date -u +%FT%TZ): $LAUNCH $BIN -case $FB_CASE -output_dir $FB_OUT ${restart[*]} ${FB_OPTS:-}" >> "$log"
signalled=0
pid=
forward() {
  signalled=1
  echo "=== $(date -u +%FT%TZ): wall-time limit near, SIGUSR1 to fluidbed (checkpoint and stop)" >> "$log"
  [ -n "$pid" ] && kill -USR1 "$pid" 2>/dev/null
}
trap forward USR1 TERM
# shellcheck disable=SC2086  # FB_OPTS is a list of options
$LAUNCH "$BIN" -case "$FB_CASE" -output_dir "$FB_OUT" "${restart[@]}" ${FB_OPTS:-} >> "$log" 2>&1 &
pid=$!
rc=0
wait "$pid" || rc=$?
while kill -0 "$pid" 2>/dev/null; do # the trap interrupted wait: let fluidbed finish its checkpoint
  rc=0
  wait "$pid" || rc=$?
done
if [ "$rc" -eq 0 ] && [ "$signalled" -eq 0 ]; then
  echo "job ${SLURM_JOB_ID:-?} $(date -u +%FT%TZ)" > "$FB_OUT/FINISHED"
fi
echo "=== job ${SLURM_JOB_ID:-?} ends, fluidbed exit $rc, signalled $signalled" >> "$log"
exit "$rc"
