#!/usr/bin/env bash
# The Slurm recipe, run for real: a one-node cluster on this machine
# (munged, slurmctld and slurmd, Debian's slurm-wlm and munge, installed
# when missing), a small synthetic campaign submitted with
# scripts/slurm/submit.sh (a job array of 4 shards and the merge after
# them), its tables compared with a plain `tracker batch` of the same
# campaign; then a shard killed while it runs (scancel), run again alone,
# and the merge again the same. Called by scripts/test.sh; needs root (it
# starts the daemons). TRACKER is the binary (default: the release build).
# `--prepare` only installs the packages (scripts/test.sh does that while
# the tests build).
set -euo pipefail
cd "$(dirname "$0")/.."
limit=${SLURM_TEST_TIMEOUT:-240}

as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo -E "$@"; fi; }
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  echo "slurm-test: installing slurm-wlm and munge"
  as_root apt-get update -qq
  DEBIAN_FRONTEND=noninteractive as_root apt-get install -y -qq --no-install-recommends \
    slurm-wlm munge >/dev/null
fi
[ "${1:-}" = --prepare ] && exit 0
tracker=$(realpath "${TRACKER:-target/release/tracker}")

work=$(mktemp -d /tmp/tracker-slurm.XXXXXX)
host=$(hostname -s)
pids=()
stop() {
  for p in "${pids[@]}"; do as_root kill "$p" 2>/dev/null || true; done
  [ -f "$work/slurmd.pid" ] && as_root kill "$(cat "$work/slurmd.pid")" 2>/dev/null || true
  [ -f "$work/slurmctld.pid" ] && as_root kill "$(cat "$work/slurmctld.pid")" 2>/dev/null || true
  [ -f "$work/munged.pid" ] && as_root kill "$(cat "$work/munged.pid")" 2>/dev/null || true
  # The daemons write their state as they shut down: wait for them (10 s
  # at most) before the folder is removed.
  for _ in $(seq 100); do
    alive=0
    for f in slurmd slurmctld munged; do
      [ -f "$work/$f.pid" ] && as_root kill -0 "$(cat "$work/$f.pid")" 2>/dev/null && alive=1
    done
    [ "$alive" = 0 ] && break
    sleep 0.1
  done
}
trap stop EXIT
fail() {
  echo "slurm-test: FAILED: $*" >&2
  for f in "$work"/*.log "$work"/jobs/*.out; do
    [ -f "$f" ] && { echo "--- $f" >&2; tail -20 "$f" >&2; }
  done
  exit 1
}

# munge: its own key, socket and pid file in the work folder.
mkdir -p "$work/munge" "$work/state" "$work/spool" "$work/jobs"
as_root dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
as_root chmod 700 "$work/munge"
as_root chmod 400 "$work/munge/munge.key"
as_root munged --force --key-file="$work/munge/munge.key" \
  --socket="$work/munge/munge.socket" --pid-file="$work/munged.pid" \
  --log-file="$work/munged.log" --seed-file="$work/munge/seed"

export SLURM_CONF=$work/slurm.conf
cat > "$SLURM_CONF" <<CONF
ClusterName=tracker-test
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
MinJobAge=600
KillWait=5
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
as_root slurmctld -c -f "$SLURM_CONF"
as_root slurmd -f "$SLURM_CONF"

deadline=$((SECONDS + limit))
wait_for() { # wait_for WHAT COMMAND...: until COMMAND succeeds
  local what=$1
  shift
  until "$@"; do
    [ $SECONDS -lt $deadline ] || fail "timed out waiting for $what"
    sleep 1
  done
}
wait_for "the node" bash -c "sinfo -h -o %t 2>/dev/null | grep -q idle"
echo "slurm-test: one-node cluster up ($(sinfo -h -o '%n %c CPUs %t'))"

# A small campaign, and the plain batch to compare with.
camp=$work/campaign
"$tracker" synth "$camp" --runs a15c18t135,a18c30t150,a15c24t140,a18c21t145 \
  --duration 30 --leadin 1.5 --stills 3 --handheld 0 -q >/dev/null
"$tracker" batch "$camp" --out "$work/plain" -q >/dev/null

state() { scontrol show job "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | sort -u | tr '\n' ' '; }
done_ok() { # done_ok JOB: true once it completed; stops the test when it cannot
  local s
  s=$(scontrol show job "$1" 2>/dev/null)
  case "$s" in
    *DependencyNeverSatisfied* | *JobState=FAILED* | *JobState=CANCELLED* | *JobState=TIMEOUT*)
      fail "job $1: $(echo "$s" | grep -o 'JobState=[A-Z_]* Reason=[^ ]*' | head -1)" ;;
  esac
  [ "$(state "$1")" = "JobState=COMPLETED " ]
}
same() { # same OUT: the campaign's and every run's tables as the plain batch's
  local t
  local tables
  tables=$(cd "$work/plain" && ls campaign.csv campaign_designs.csv */angles.csv */cycles.csv */markers.csv)
  [ "$(echo "$tables" | wc -l)" -eq 14 ] || fail "the plain batch's tables: $tables"
  for t in $tables; do
    cmp -s "$work/plain/$t" "$1/$t" || fail "$1/$t differs from the plain batch's: $(diff "$work/plain/$t" "$1/$t" | head -5)"
  done
}

# 1. The array and the merge, as the recipe submits them.
export TRACKER=$tracker
cd "$work/jobs"
ids=$("$OLDPWD/scripts/slurm/submit.sh" "$camp" "$work/slurm" 4)
cd "$OLDPWD"
array=$(echo "$ids" | awk '/^array/ {print $2}')
merge=$(echo "$ids" | awk '/^merge/ {print $2}')
wait_for "the merge job $merge" done_ok "$merge"
same "$work/slurm"
echo "slurm-test: array $array (4 shards) and merge $merge: tables identical to the plain batch's"

# 2. A shard killed while it runs, then run again alone.
cd "$work/jobs"
ids=$("$OLDPWD/scripts/slurm/submit.sh" "$camp" "$work/again" 4)
cd "$OLDPWD"
array=$(echo "$ids" | awk '/^array/ {print $2}')
merge=$(echo "$ids" | awk '/^merge/ {print $2}')
# Cancelled as soon as it runs, its one run (the campaign's third) not
# yet written.
running() { squeue -h -j "${array}_2" -t R -o %i 2>/dev/null | grep -q .; }
until running; do
  [ $SECONDS -lt $deadline ] || fail "timed out waiting for shard 2 to start"
  sleep 0.1
done
scancel "${array}_2"
wait_for "shard 2 to end" bash -c "! squeue -h -j ${array}_2 -o %i 2>/dev/null | grep -q ."
[ "$(state "${array}_2")" = "JobState=CANCELLED " ] || fail "shard 2 was not cancelled: $(state "${array}_2")"
[ ! -e "$work/again/a18c21t145/summary.json" ] || fail "shard 2 finished its run before it was cancelled"
echo "slurm-test: shard 2 cancelled while it ran"
scancel "$merge" 2>/dev/null || true
wait_for "the other shards" bash -c "! squeue -h -j $array -o %i 2>/dev/null | grep -q ."
cd "$work/jobs"
rerun=$(CAMPAIGN=$camp OUT=$work/again SHARDS=4 sbatch --parsable --array=2 --export=ALL \
  "$OLDPWD/scripts/slurm/array.sbatch")
merge=$(OUT=$work/again sbatch --parsable --dependency="afterok:${rerun%%;*}" --export=ALL \
  "$OLDPWD/scripts/slurm/merge.sbatch")
cd "$OLDPWD"
wait_for "the merge after the rerun" done_ok "$merge"
same "$work/again"
echo "slurm-test: shard 2 run again alone, merge $merge: tables identical to the plain batch's"
stop
trap - EXIT
rm -rf "$work" 2>/dev/null || { sleep 2; rm -rf "$work"; }
echo "slurm-test: passed in ${SECONDS} s"
