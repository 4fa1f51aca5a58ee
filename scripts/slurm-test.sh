#!/usr/bin/env bash
# Tests scripts/slurm-sweep.sh against a real Slurm on this one machine:
# installs Debian's slurm-wlm and munge when missing, starts munged,
# slurmctld and slurmd on a configuration of their own in a temporary
# folder (localhost as controller and the only node, 2 CPUs, no cgroups,
# ports of their own), submits a small sweep as a 4-task job array and its
# merge job, waits for them, and compares the merged sweep byte for byte
# with the same sweep run in one process. The daemons are stopped by the
# pids in their pid files, also when a step fails (trap).
#
#   sudo scripts/slurm-test.sh      (as root; cargo build --release first)
#   cargo test --release --test slurm -- --ignored     (the same, from cargo)
#
# Environment: DLONET (the binary, default target/release/dlonet),
# TRIALS (per level, default 8), KEEP=1 keeps the temporary folder.
# Prints "slurm-test: ok ..." and exits 0 when the bytes agree.
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
cd "$ROOT"
DLONET=$(realpath "${DLONET:-target/release/dlonet}")
TRIALS=${TRIALS:-8}
say() { echo "slurm-test: $*"; }
fail() { echo "slurm-test: FAILED: $*" >&2; exit 1; }

[ "$(id -u)" = 0 ] || fail "run as root (it installs packages and starts munged, slurmctld, slurmd)"
[ -x "$DLONET" ] || fail "no dlonet binary at $DLONET: cargo build --release first"
start_all=$(date +%s.%N)
if ! command -v slurmctld > /dev/null || ! command -v slurmd > /dev/null || ! command -v munged > /dev/null; then
  say "installing slurm-wlm and munge"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge > /dev/null
fi

T=$(mktemp -d /tmp/dlonet-slurm.XXXXXX)
chmod 755 "$T"
export SLURM_CONF=$T/slurm.conf
jobs_submitted=""

stop() {
  local rc=$?
  set +e
  if [ -n "$jobs_submitted" ] && [ -f "$T/slurmctld.pid" ]; then
    scancel $jobs_submitted 2> /dev/null
    sleep 1
  fi
  for d in slurmd slurmctld munge/munged; do
    local f=$T/$d.pid
    [ -f "$f" ] || continue
    local pid
    pid=$(cat "$f")
    kill "$pid" 2> /dev/null
    for _ in $(seq 50); do kill -0 "$pid" 2> /dev/null || break; sleep 0.1; done
    kill -0 "$pid" 2> /dev/null && kill -9 "$pid" 2> /dev/null
  done
  if [ "$rc" != 0 ]; then
    for log in "$T"/slurmctld.log "$T"/slurmd.log "$T"/out/logs/*.out; do
      [ -f "$log" ] && { echo "--- $log (last lines)" >&2; tail -n 15 "$log" >&2; }
    done
  fi
  if [ "${KEEP:-0}" = 1 ] || [ "$rc" != 0 ]; then
    echo "slurm-test: kept $T" >&2
  else
    rm -rf "$T"
  fi
  exit "$rc"
}
trap stop EXIT

# Two free TCP ports for slurmctld and slurmd (another Slurm may use the defaults).
free_port() {
  local p
  for p in $(shuf -i 20000-29999 -n 50); do
    if ! ss -Htln "sport = :$p" | grep -q .; then echo "$p"; return; fi
  done
  fail "no free port"
}
ctld_port=$(free_port)
slurmd_port=$(free_port)
[ "$ctld_port" != "$slurmd_port" ] || slurmd_port=$((ctld_port + 1))

# munge: a key of 1024 random bytes, owned by munge, mode 400; the daemon
# as the munge user with its socket, pid and log in a folder of its own.
mkdir -p "$T/munge"
dd if=/dev/urandom of="$T/munge/munge.key" bs=1024 count=1 status=none
chown -R munge:munge "$T/munge"
chmod 700 "$T/munge"
chmod 400 "$T/munge/munge.key"
runuser -u munge -- munged --force --key-file="$T/munge/munge.key" --socket="$T/munge/munge.socket" \
  --pid-file="$T/munge/munged.pid" --log-file="$T/munge/munged.log" --seed-file="$T/munge/munged.seed"
for _ in $(seq 50); do [ -S "$T/munge/munge.socket" ] && break; sleep 0.1; done
munge -n -S "$T/munge/munge.socket" | unmunge -S "$T/munge/munge.socket" > /dev/null || fail "munge does not work"

host=$(hostname -s)
mkdir -p "$T/state" "$T/spool"
cat > "$SLURM_CONF" << CONF
ClusterName=dlonettest
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$T/munge/munge.socket
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
MinJobAge=600
NodeName=$host NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=dlonet Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF

slurmctld -c
slurmd
state=""
for _ in $(seq 60); do
  state=$(sinfo -h -o %T 2> /dev/null || true)
  [ "$state" = idle ] && break
  sleep 0.5
done
[ "$state" = idle ] || fail "the node is not idle after 30 s (state: ${state:-none})"
say "slurm up: $(sinfo -h -o '%P %D %c %T')"

ARGS=(scenes/paper_block --task A --strategies open-loop --levels 0.5,1 --trials "$TRIALS")
start=$(date +%s.%N)
ids=$(DLONET=$DLONET scripts/slurm-sweep.sh submit -n 4 -o "$T/out" --plot -- "${ARGS[@]}")
array=$(echo "$ids" | awk '/^array/ {print $2}')
merge=$(echo "$ids" | awk '/^merge/ {print $2}')
jobs_submitted="$array $merge"
say "submitted array job $array (4 tasks) and merge job $merge (afterok:$array)"
merge_state=""
for _ in $(seq 600); do
  merge_state=$(scontrol show job "$merge" -o 2> /dev/null | grep -o 'JobState=[A-Z_]*' | cut -d= -f2)
  case "$merge_state" in
    COMPLETED) break ;;
    FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY) fail "merge job $merge: $merge_state" ;;
  esac
  if scontrol show job "$merge" -o 2> /dev/null | grep -q 'Reason=DependencyNeverSatisfied'; then
    fail "an array task failed: the merge's dependency can never be satisfied"
  fi
  sleep 0.5
done
[ "$merge_state" = COMPLETED ] || fail "merge job $merge not done after 300 s (state: ${merge_state:-unknown})"
slurm_s=$(echo "$(date +%s.%N) - $start" | bc)
for i in 0 1 2 3; do
  grep -q "^shard $((i + 1))/4 done" "$T/out/logs/shard-$i.out" || fail "array task $i left no shard"
done
jobs_submitted=""

start=$(date +%s.%N)
"$DLONET" sweep "${ARGS[@]}" -o "$T/single" --plot "$T/single/plot.svg" --json > /dev/null
single_s=$(echo "$(date +%s.%N) - $start" | bc)
for f in sweep.json sweep.csv trials.csv plot.svg; do
  cmp "$T/out/merged/$f" "$T/single/$f" || fail "$f of the Slurm merge differs from the single run"
done
trials=$(grep -c . "$T/single/trials.csv")
total_s=$(echo "$(date +%s.%N) - $start_all" | bc)
say "ok: merged result of 4 array tasks byte-identical to the single run" \
  "(sweep.json, sweep.csv, trials.csv, plot.svg; $((trials - 1)) trials);" \
  "array + merge ${slurm_s} s, single run ${single_s} s, whole test ${total_s} s"
