#!/bin/bash
# Integration test of the sharded sweep on a real one-node SLURM (issue 17): installs
# Debian's slurm-wlm and munge if they are missing, starts munged, slurmctld and slurmd on
# localhost with a private configuration, runs validation/slurm/sweep.sbatch as a 4-task
# array over a small grid, merges the shards and compares the merged table with the same
# sweep run in one local process (same points and branches, same classes, energies to
# 1e-9). Run as root from the repository root after `cargo build --release`:
#
#   bash validation/slurm/test_local_slurm.sh
#
# Prints "slurm sweep: PASS" (exit 0) or what differs (exit 1). Outside `cargo test`: it
# needs root and starts daemons.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
FV=$ROOT/target/release/flexovesicle
[ -x "$FV" ] || { echo "build first: cargo build --release" >&2; exit 2; }
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge
fi
W=$(mktemp -d /tmp/fv-slurm.XXXXXX)
chmod 755 "$W"
mkdir -p "$W/state" "$W/spool" "$W/run"
cleanup() {
    [ -f "$W/slurmd.pid" ] && kill "$(cat "$W/slurmd.pid")" 2>/dev/null || true
    [ -f "$W/slurmctld.pid" ] && kill "$(cat "$W/slurmctld.pid")" 2>/dev/null || true
    [ -n "${MUNGE_PID:-}" ] && kill "$MUNGE_PID" 2>/dev/null || true
}
trap cleanup EXIT

# munge: a key of its own, a socket in the work directory
mkdir -p "$W/munge"
dd if=/dev/urandom of="$W/munge/munge.key" bs=1024 count=1 status=none
chown -R munge:munge "$W/munge" 2>/dev/null || true
chmod 755 "$W/munge"; chmod 400 "$W/munge/munge.key"
SOCK=$W/munge/munge.socket
runuser -u munge -- /usr/sbin/munged --key-file="$W/munge/munge.key" \
    --socket="$SOCK" --pid-file="$W/munge/munged.pid" --log-file="$W/munge/munged.log" \
    --seed-file="$W/munge/munge.seed"
sleep 1
MUNGE_PID=$(cat "$W/munge/munged.pid")

HOST=$(hostname -s)
CPUS=$(nproc)
cat > "$W/slurm.conf" <<CONF
ClusterName=fvtest
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$SOCK
CredType=cred/munge
StateSaveLocation=$W/state
SlurmdSpoolDir=$W/spool
SlurmctldPidFile=$W/slurmctld.pid
SlurmdPidFile=$W/slurmd.pid
SlurmctldLogFile=$W/slurmctld.log
SlurmdLogFile=$W/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=$HOST CPUs=$CPUS State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$W/slurm.conf
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 30); do
    sinfo -h -o %T 2>/dev/null | grep -qE '^idle' && break
    sleep 1
done
sinfo

GRID=(--area 1.1:1.25:0.05 --volume 0.7:0.85:0.05 --field 0)
cd "$W"
t0=$(date +%s.%N)
"$FV" sweep "${GRID[@]}" --records local.jsonl 2> local.log || true
t1=$(date +%s.%N)
# a task exits 1 when a point of its shard has no valid state (its record says why):
# sbatch --wait then exits non-zero, and the comparison below is what decides
sbatch --wait --array=1-4 --chdir="$W" \
    --export=ALL,FV="$FV",AREA=1.1:1.25:0.05,VOLUME=0.7:0.85:0.05,FIELD=0,OUT=shard \
    "$ROOT/validation/slurm/sweep.sbatch" || echo "(some array tasks exited 1)"
sacct >/dev/null 2>&1 || true
t2=$(date +%s.%N)
ls shard.*.jsonl
"$FV" sweep merge --out merged.jsonl shard.*.jsonl
grep -h "points solved" fv-sweep.*.log
python3 - local.jsonl merged.jsonl <<'PY'
import json, sys
def table(path):
    t = {}
    for line in open(path):
        r = json.loads(line)
        t[(r["point"], r["branch"])] = (r["class"], r["energy"], r["status"])
    return t
a, b = table(sys.argv[1]), table(sys.argv[2])
bad = [k for k in a if k not in b or a[k][0] != b[k][0] or a[k][2] != b[k][2]
       or abs(a[k][1] - b[k][1]) > 1e-9 * abs(a[k][1])]
bad += [k for k in b if k not in a]
print(f"local {len(a)} records, merged {len(b)} records, {len(bad)} differ")
for k in bad[:10]:
    print(k, a.get(k), b.get(k))
sys.exit(1 if bad else 0)
PY
echo "local run $(echo "$t1 - $t0" | bc) s, 4-task array $(echo "$t2 - $t1" | bc) s"
echo "slurm sweep: PASS"
