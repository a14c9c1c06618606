#!/usr/bin/env bash
# The Slurm recipe, run for real: a one-node cluster on this machine
# (munged, slurmctld and slurmd, Debian's slurm-wlm and munge, installed
# when missing), a small synthetic campaign submitted with
# scripts/slurm/submit.sh (a job array of 4 shards and the merge after
# them), its tables compared with a plain `tracker batch` of the same
# campaign; then a shard killed while it runs (scancel), run again alone,
# and the merge again the same. Called by scripts/test.sh; needs root (it
# starts the daemons). TRACKER is the binary (default: the release build).
set -euo pipefail
cd "$(dirname "$0")/.."
tracker=$(realpath "${TRACKER:-target/release/tracker}")
limit=${SLURM_TEST_TIMEOUT:-240}

SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  echo "slurm-test: installing slurm-wlm and munge"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
    slurm-wlm munge >/dev/null
fi

work=$(mktemp -d /tmp/tracker-slurm.XXXXXX)
host=$(hostname -s)
pids=()
stop() {
  for p in "${pids[@]}"; do $SUDO kill "$p" 2>/dev/null || true; done
  [ -f "$work/slurmd.pid" ] && $SUDO kill "$(cat "$work/slurmd.pid")" 2>/dev/null || true
  [ -f "$work/slurmctld.pid" ] && $SUDO kill "$(cat "$work/slurmctld.pid")" 2>/dev/null || true
  [ -f "$work/munged.pid" ] && $SUDO kill "$(cat "$work/munged.pid")" 2>/dev/null || true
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
$SUDO dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
$SUDO chmod 700 "$work/munge"
$SUDO chmod 400 "$work/munge/munge.key"
$SUDO munged --force --key-file="$work/munge/munge.key" \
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
$SUDO -E slurmctld -c -f "$SLURM_CONF"
$SUDO -E slurmd -f "$SLURM_CONF"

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
  --duration 7 --leadin 1 --stills 3 --handheld 0 -q >/dev/null
"$tracker" batch "$camp" --out "$work/plain" -q >/dev/null

state() { scontrol show job "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | sort -u | tr '\n' ' '; }
done_ok() { [ "$(state "$1")" = "JobState=COMPLETED " ]; }
same() { # same OUT: the campaign's tables as the plain batch's
  for t in campaign.csv campaign_designs.csv; do
    cmp -s "$work/plain/$t" "$1/$t" || fail "$1/$t differs from the plain batch's: $(diff "$work/plain/$t" "$1/$t" | head -5)"
  done
}

# 1. The array and the merge, as the recipe submits them.
cd "$work/jobs"
ids=$("$OLDPWD/scripts/slurm/submit.sh" "$camp" "$work/slurm" 4)
cd "$OLDPWD"
array=$(echo "$ids" | awk '/^array/ {print $2}')
merge=$(echo "$ids" | awk '/^merge/ {print $2}')
export TRACKER=$tracker
wait_for "the merge job $merge" done_ok "$merge"
same "$work/slurm"
echo "slurm-test: array $array (4 shards) and merge $merge: tables identical to the plain batch's"

# 2. A shard killed while it runs, then run again alone.
cd "$work/jobs"
ids=$("$OLDPWD/scripts/slurm/submit.sh" "$camp" "$work/again" 4)
cd "$OLDPWD"
array=$(echo "$ids" | awk '/^array/ {print $2}')
merge=$(echo "$ids" | awk '/^merge/ {print $2}')
running() { squeue -h -j "${array}_2" -t R -o %i 2>/dev/null | grep -q .; }
wait_for "shard 2 to start" running
sleep 2
scancel "${array}_2"
wait_for "shard 2 to end" bash -c "! squeue -h -j ${array}_2 -o %i 2>/dev/null | grep -q ."
echo "slurm-test: shard 2 cancelled while running ($(state "${array}_2"))"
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
rm -rf "$work"
echo "slurm-test: passed in ${SECONDS} s"
