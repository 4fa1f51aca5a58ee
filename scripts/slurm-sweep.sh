#!/usr/bin/env bash
# A dlonet sweep on a Slurm cluster: a job array with one shard of the sweep
# per array task, and a merge job that starts once every task has succeeded
# (--dependency=afterok on the array). The merge is byte for byte the sweep
# run in one process (DESIGN §11); scripts/slurm-test.sh checks that against
# a real Slurm on one machine.
#
# Submit (prints "array JOBID" and "merge JOBID"):
#   scripts/slurm-sweep.sh submit [-n SHARDS] [-o DIR] [-p PARTITION] [-t TIME]
#                                 [-c CPUS] [-m MAXRUN] [--plot] -- SWEEP-ARGS...
#   SWEEP-ARGS: what `dlonet sweep` takes, less --shard and -o:
#     SCENE --task T --strategies LIST --levels LIST --trials N [--net NET] [--seed S]
#   -n SHARDS     array size, one shard per task (default 4)
#   -o DIR        results: DIR/shard-I (I = 1..SHARDS), the whole sweep in
#                 DIR/merged, Slurm's logs in DIR/logs (default sweeps/slurm-<time>)
#   -p PARTITION  the partition (default: the cluster's default partition)
#   -t TIME       time limit of each task and of the merge (default 01:00:00)
#   -c CPUS       CPUs per task (default 1); dlonet runs that many threads
#   -m MAXRUN     at most this many tasks at once (sbatch --array=...%MAXRUN)
#   --plot        also write DIR/merged/plot.svg
#   DLONET        environment: the dlonet binary (default target/release/dlonet here)
#   SBATCH_EXTRA  environment: more sbatch options for both jobs (e.g. "--account=X")
#
# On a real cluster: submit from a checkout on a file system every node
# mounts (home or shared scratch), with the binary built there
# (cargo build --release) or DLONET pointing at one; DIR must be on such a
# file system too, since tasks write their shards there and the merge job
# reads them. The scene, program and net paths in SWEEP-ARGS are taken
# relative to the submit folder (the jobs run there, --chdir). For
# example, 1000 trials a cell over 100 tasks, at most 20 at once:
#   scripts/slurm-sweep.sh submit -p batch -n 100 -m 20 -c 2 --plot \
#     -o /scratch/$USER/sweeps/paper_block-A -- scenes/paper_block --task A \
#     --strategies open-loop,net-path --net nets/paper_block-A.net.json \
#     --levels 0.5,1,2 --trials 1000
#   squeue -u $USER; then DIR/merged/sweep.json, sweep.csv, trials.csv, plot.svg.
# A failed task leaves the merge job pending with reason
# DependencyNeverSatisfied: look at DIR/logs/shard-*.out, resubmit that
# shard by hand (dlonet sweep ... --shard I/N -o DIR/shard-I) and run the
# merge (scripts/slurm-sweep.sh merge DIR N).
#
# What the jobs run (also usable by hand):
#   scripts/slurm-sweep.sh shard DIR -- SWEEP-ARGS...   one array task's shard
#   scripts/slurm-sweep.sh merge DIR N [--plot]         the merge of N shards
set -euo pipefail

die() { echo "slurm-sweep: $*" >&2; exit 2; }

mode=${1:-}
[ -n "$mode" ] || die "usage: $0 submit|shard|merge ... (see the comment at the top)"
shift

case "$mode" in
submit)
  shards=4 dir="sweeps/slurm-$(date +%Y%m%d-%H%M%S)" partition="" time=01:00:00 cpus=1 maxrun="" plot=""
  while [ $# -gt 0 ] && [ "$1" != "--" ]; do
    case "$1" in
      -n) shards=$2; shift 2 ;;
      -o) dir=$2; shift 2 ;;
      -p) partition=$2; shift 2 ;;
      -t) time=$2; shift 2 ;;
      -c) cpus=$2; shift 2 ;;
      -m) maxrun=$2; shift 2 ;;
      --plot) plot=--plot; shift ;;
      *) die "unknown option $1" ;;
    esac
  done
  [ "${1:-}" = "--" ] || die "submit: the sweep's arguments follow --"
  shift
  [ $# -gt 0 ] || die "submit: no sweep arguments after --"
  [[ "$shards" =~ ^[1-9][0-9]*$ ]] || die "-n $shards: expected a number of shards >= 1"
  for a in "$@"; do
    case "$a" in --shard|--shard=*|-o|--output|--output=*) die "submit: $a is set per task, leave it out" ;; esac
  done
  export DLONET=$(realpath "${DLONET:-target/release/dlonet}")
  [ -x "$DLONET" ] || die "no dlonet binary at $DLONET (cargo build --release, or set DLONET)"
  mkdir -p "$dir/logs"
  dir=$(realpath "$dir")
  common=(--parsable --chdir "$PWD" --time "$time" ${partition:+--partition "$partition"} ${SBATCH_EXTRA:-})
  array=$(sbatch "${common[@]}" --job-name dlonet-sweep --cpus-per-task "$cpus" \
    --array "0-$((shards - 1))${maxrun:+%$maxrun}" --output "$dir/logs/shard-%a.out" \
    "$0" shard "$dir" -- "$@")
  array=${array%%;*}
  merge=$(sbatch "${common[@]}" --job-name dlonet-sweep-merge --dependency "afterok:$array" \
    --output "$dir/logs/merge.out" "$0" merge "$dir" "$shards" $plot)
  merge=${merge%%;*}
  echo "array $array"
  echo "merge $merge"
  ;;
shard)
  dir=$1; shift
  [ "${1:-}" = "--" ] && shift
  : "${SLURM_ARRAY_TASK_ID:?not in a Slurm array task}" "${SLURM_ARRAY_TASK_COUNT:?}"
  index=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0} + 1))
  export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
  "${DLONET:-target/release/dlonet}" sweep "$@" --shard "$index/$SLURM_ARRAY_TASK_COUNT" \
    -o "$dir/shard-$index" --json > /dev/null
  echo "shard $index/$SLURM_ARRAY_TASK_COUNT done on $(hostname -s) with $RAYON_NUM_THREADS threads: $dir/shard-$index"
  ;;
merge)
  dir=$1 shards=$2 plot=${3:-}
  inputs=()
  for i in $(seq 1 "$shards"); do inputs+=("$dir/shard-$i"); done
  "${DLONET:-target/release/dlonet}" sweep merge "${inputs[@]}" -o "$dir/merged" \
    ${plot:+--plot "$dir/merged/plot.svg"}
  ;;
*)
  die "unknown mode $mode: submit, shard or merge"
  ;;
esac
