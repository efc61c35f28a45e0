#!/bin/bash
# fluidbed on a cluster: submits the five seed cases as restart chains, or a strong- or weak-scaling study, to
# SLURM or PBS. --dry-run prints what would be submitted and submits nothing. docs/jobscripts.md has the details.
#
#   jobscripts/submit.sh [options] seed   [--cases 01,02,04,08,16] [--ranks 64]
#   jobscripts/submit.sh [options] strong --case FILE --ranks 8,16,32,64 [--maps dmda,metis] [--run-time T]
#                                         [--restart CHECKPOINT]
#   jobscripts/submit.sh [options] weak   --case FILE --ranks 1,2,4,8 [--maps dmda,metis] [--run-time T]
# options:
#   --dry-run                print the submissions only
#   --scheduler slurm|pbs|local  default: slurm if sbatch is on PATH, else pbs if qsub is, else slurm;
#                            local runs the points here, one after the other (mpiexec, no batch system), and
#                            records each rank's CPU share and the machine's other load in the point's log
#   --repeats N              strong/weak: run every point N times, interleaved (default 1)
#   --mpiexec "..."          local: the launcher (default mpiexec; e.g. "mpiexec --bind-to core")
#   --out DIR                where the runs go (default runs)
#   --ranks-per-node N       MPI ranks per node (default 32)
#   --max-walltime H:MM:SS   the queue's limit per job (default 24:00:00); longer runs become restart chains
#   --throughput X           particle-steps/s per core to plan with (default 5.0e6, see docs/jobscripts.md)
#   --efficiency E           parallel efficiency to plan with (default 0.6)
#   --account A, --partition P (SLURM) / --queue Q (PBS), --bin PATH (default build/bin/fluidbed)
#   --opts "..."             extra fluidbed options for every run
#   --pbs-select "..."       PBS resource request instead of select=NODES:ncpus=RPN:mpiprocs=RPN (Torque:
#                            "nodes=2:ppn=32")
# After a scaling study: jobscripts/collect.sh DIR (table and chart from the runs' logs).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
src=$(cd "$here/.." && pwd)
# shellcheck source=jobscripts/lib.sh
source "$here/lib.sh"
exec 3>&1 # what the user reads (the plan, the dry-run lines); stdout inside $(submit ...) carries job ids

dry=0 sched="" out=runs rpn=32 maxwall=24:00:00 tpc=5.0e6 eff=0.6 account="" partition="" bin=build/bin/fluidbed
opts="" pbs_select="" mpiexec=mpiexec repeats=1 mode="" cases="01,02,04,08,16" ranks="" case_file="" maps="dmda,metis" run_time="" restart=""
# The seed cases: METIS map, rebalanced when the particle imbalance passes 1.05 (docs/partition.md)
seed_opts="-partition_map metis -partition_weight particles -partition_rebalance_threshold 1.05 -partition_check_interval 50"

die() { echo "submit.sh: $*" >&2; exit 2; }
need() { [ $# -ge 2 ] || die "$1 needs a value"; }
while [ $# -gt 0 ]; do
  case "$1" in
    --dry-run) dry=1 ;;
    --scheduler) need "$@"; sched=$2; shift ;;
    --out) need "$@"; out=$2; shift ;;
    --ranks-per-node) need "$@"; rpn=$2; shift ;;
    --max-walltime) need "$@"; maxwall=$2; shift ;;
    --throughput) need "$@"; tpc=$2; shift ;;
    --efficiency) need "$@"; eff=$2; shift ;;
    --account) need "$@"; account=$2; shift ;;
    --partition | --queue) need "$@"; partition=$2; shift ;;
    --bin) need "$@"; bin=$2; shift ;;
    --opts) need "$@"; opts=$2; shift ;;
    --pbs-select) need "$@"; pbs_select=$2; shift ;;
    --mpiexec) need "$@"; mpiexec=$2; shift ;;
    --repeats) need "$@"; repeats=$2; shift ;;
    --cases) need "$@"; cases=$2; shift ;;
    --ranks) need "$@"; ranks=$2; shift ;;
    --case) need "$@"; case_file=$2; shift ;;
    --maps) need "$@"; maps=$2; shift ;;
    --run-time) need "$@"; run_time=$2; shift ;;
    --restart) need "$@"; restart=$2; shift ;;
    seed | strong | weak) [ -z "$mode" ] || die "one of seed, strong, weak"; mode=$1 ;;
    -h | --help) awk 'NR > 1 && !/^#/ { exit } NR > 1' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) die "unknown argument '$1' (--help lists them)" ;;
  esac
  shift
done
[ -n "$mode" ] || die "say what to submit: seed, strong or weak (--help)"
if [ -z "$sched" ]; then
  if command -v sbatch > /dev/null; then sched=slurm; elif command -v qsub > /dev/null; then sched=pbs; else sched=slurm; fi
fi
[ "$sched" = slurm ] || [ "$sched" = pbs ] || [ "$sched" = local ] || die "--scheduler is slurm, pbs or local, not '$sched'"
[[ "$repeats" =~ ^[1-9][0-9]*$ ]] || die "--repeats takes a positive count, not '$repeats'"
if [ "$dry" -eq 0 ] && [ "$sched" != local ]; then
  tool=$([ "$sched" = slurm ] && echo sbatch || echo qsub)
  command -v "$tool" > /dev/null || die "$tool is not on PATH: run on the cluster's login node, or use --dry-run"
  [ -x "$src/$bin" ] || [ -x "$bin" ] || die "$bin not found: build first (cmake --build build) or give --bin"
fi
case "$out" in /*) ;; *) out="$PWD/$out" ;; esac # the jobs run in the source tree: give them absolute paths
maxs=$(fb_seconds "$maxwall")
((maxs > 900)) || die "--max-walltime $maxwall is too short for a checkpointing run (at least 0:15:01)"

# Round a job length up to 5 minutes, at least 10 minutes, at most the queue's limit.
job_time() { awk -v s="$1" -v m="$maxs" 'BEGIN { s = 300 * int((s + 299) / 300); if (s < 600) s = 600; if (s > m) s = m; print s }'; }

# submit NAME RANKS SECONDS CASE OUTDIR OPTS DEPENDENCY -> prints the job id (or a placeholder on a dry run)
submit() {
  local name=$1 np=$2 secs=$3 cfile=$4 odir=$5 fopts dep=$7 nodes cmd=() words
  read -r -a words <<< "$6"
  fopts="${words[*]}"
  nodes=$(((np + rpn - 1) / rpn))
  local per=$((np < rpn ? np : rpn))
  if [ "$sched" = local ]; then # this machine, no batch system: run now, in order
    cmd=(env "FB_SRC=$src" "FB_CASE=$cfile" "FB_OUT=$odir" "FB_BIN=$bin" "FB_NP=$np" "FB_OPTS=$fopts"
      "FB_MPIEXEC=$mpiexec" bash "$here/local/run-point.sh")
  elif [ "$sched" = slurm ]; then
    cmd=(sbatch --parsable --job-name="$name" --ntasks="$np" --nodes="$nodes" --time="$(fb_hms "$secs")")
    [ -n "$account" ] && cmd+=(--account="$account")
    [ -n "$partition" ] && cmd+=(--partition="$partition")
    [ -n "$dep" ] && cmd+=(--dependency="afterany:$dep")
    cmd+=(--export="ALL,FB_SRC=$src,FB_CASE=$cfile,FB_OUT=$odir,FB_BIN=$bin,FB_OPTS=$fopts" "$here/slurm/fluidbed.sbatch")
  else
    local sel=${pbs_select:-select=$nodes:ncpus=$per:mpiprocs=$per}
    cmd=(qsub -N "$name" -l "$sel" -l "walltime=$(fb_hms "$secs")")
    [ -n "$account" ] && cmd+=(-A "$account")
    [ -n "$partition" ] && cmd+=(-q "$partition")
    [ -n "$dep" ] && cmd+=(-W "depend=afterany:$dep")
    cmd+=(-v "FB_SRC=$src,FB_CASE=$cfile,FB_OUT=$odir,FB_BIN=$bin,FB_NP=$np,FB_WALL=$secs,FB_OPTS=$fopts" "$here/pbs/fluidbed.pbs")
  fi
  if [ "$dry" -eq 1 ]; then
    local line="[dry-run]" a
    for a in "${cmd[@]}"; do # shell-quoted only where needed, so the line can be pasted
      if [[ "$a" =~ ^[A-Za-z0-9_=,:/.+@%-]+$ ]]; then line+=" $a"; else line+=" '${a//\'/\'\\\'\'}'"; fi
    done
    echo "$line" >&3
    echo "<$name>"
  elif [ "$sched" = local ]; then
    echo "# running $name ($np ranks) ..." >&3
    "${cmd[@]}" >&3 2>&1 || echo "# $name failed (exit $?): see $odir/fluidbed.log" >&3
    tail -n 1 "$odir/fluidbed.log" | sed 's/^/#   /' >&3
    echo "$name"
  else
    mkdir -p "$odir"
    "${cmd[@]}" | tr -d '[:space:]' | sed 's/;.*//'
  fi
}

ranks_list() { tr ',' ' ' <<< "$1"; }

case "$mode" in
  seed)
    np=${ranks:-64}
    for c in $(ranks_list "$cases"); do
      cfile=cases/seed_${c}bar.yaml
      [ -e "$src/$cfile" ] || die "$cfile does not exist (the seed cases are 01, 02, 04, 08, 16)"
      est=$(fb_estimate_seconds "$src/$cfile" "$np" "$tpc" "$eff")
      usable=$((maxs - 420)) # 300 s checkpoint margin and 120 s for the restart's set-up in every link
      links=$(((est + usable - 1) / usable))
      secs=$(job_time "$((links > 1 ? maxs : est))")
      echo "# seed_${c}bar: $(fb_yaml_get "$src/$cfile" bed count) particles, $(fb_yaml_get "$src/$cfile" run time) s," \
        "DEM dt $(fb_dem_dt "$src/$cfile") s; at $tpc particle-steps/s per core x $np ranks x efficiency $eff:" \
        "about $(fb_hms "$est"), $links job(s) of $(fb_hms "$secs");" \
        "$(awk -v s="$est" -v p="$np" 'BEGIN { printf "%.0f", s * p / 3600 }') core-hours" >&3
      dep=""
      for ((l = 1; l <= links; l++)); do
        dep=$(submit "seed_${c}bar-$l" "$np" "$secs" "$cfile" "$out/seed_${c}bar" "$seed_opts $opts" "$dep")
        [ "$dry" -eq 1 ] || echo "seed_${c}bar link $l: job $dep"
      done
    done
    ;;
  strong | weak)
    [ -n "$case_file" ] || die "$mode needs --case FILE"
    [ -e "$src/$case_file" ] || [ -e "$case_file" ] || die "$case_file does not exist"
    cpath=$([ -e "$src/$case_file" ] && echo "$src/$case_file" || echo "$case_file")
    [ -n "$ranks" ] || die "$mode needs --ranks LIST (e.g. 1,2,4,8)"
    T=${run_time:-0.05}
    name=$(basename "$case_file" .yaml)
    base=""
    [ "$mode" = strong ] && [ -z "$restart" ] && echo "# note: no --restart: every point starts from the inserted" \
      "bed (a falling lattice); give a fluidized checkpoint for representative numbers (docs/jobscripts.md)" >&3
    for ((rep = 1; rep <= repeats; rep++)); do # repeats interleaved: rank counts and maps alternate
    suffix=$([ "$repeats" -gt 1 ] && echo "_r$rep" || true)
    base=""
    for np in $(ranks_list "$ranks"); do
      base=${base:-$np}
      extra="" count=$(fb_yaml_get "$cpath" bed count 0)
      if [ "$mode" = weak ]; then # the cross-section (cells and particles) grows with the ranks; the height stays
        f=$((np / base))
        ((f * base == np)) || die "weak scaling: $np ranks is not a multiple of the first count $base"
        read -r fx fy <<< "$(fb_factor2 "$f")"
        lx=$(fb_yaml_get "$cpath" domain lx 0.025) ly=$(fb_yaml_get "$cpath" domain ly 0.025)
        nx=$(fb_yaml_get "$cpath" grid nx 20) ny=$(fb_yaml_get "$cpath" grid ny 20)
        count=$((count * f))
        extra=$(awk -v lx="$lx" -v ly="$ly" -v fx="$fx" -v fy="$fy" 'BEGIN { printf "-domain_lx %.6g -domain_ly %.6g", lx * fx, ly * fy }')
        extra="$extra -grid_nx $((nx * fx)) -grid_ny $((ny * fy)) -bed_count $count"
      fi
      [ -n "$restart" ] && extra="$extra -restart $restart"
      # the point's length at half the planned efficiency (a short run pays set-up and warm-up)
      est=$(fb_estimate_seconds "$cpath" "$np" "$tpc" "$(awk -v e="$eff" 'BEGIN { print e / 2 }')" "$T" "$count")
      for m in $(ranks_list "$maps"); do
        [ "$m" = dmda ] || [ "$m" = metis ] || die "--maps takes dmda and/or metis, not '$m'"
        popts="-run_time $T -output_interval 0 -checkpoint_interval 0 -run_progress_interval 0 -log_view -partition_map $m"
        # metis: rebalanced by particle count; dmda: the DMDA map as it is, whatever the case file asks (a reference)
        if [ "$m" = metis ]; then popts="$popts -partition_weight particles -partition_rebalance_threshold 1.02 -partition_check_interval 10"
        else popts="$popts -partition_rebalance_threshold 0"; fi
        id=$(submit "${mode}_${name}_np${np}_$m$suffix" "$np" "$(job_time "$est")" "$case_file" \
          "$out/$mode/${name}_np${np}_$m$suffix" "$popts $extra $opts" "")
        [ "$dry" -eq 1 ] || [ "$sched" = local ] || echo "$mode ${name} np$np $m: job $id"
      done
    done
    done
    echo "# when the jobs are done: jobscripts/collect.sh $out/$mode" >&3
    ;;
esac
