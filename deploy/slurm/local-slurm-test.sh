#!/usr/bin/env bash
# Runs deploy/slurm/sweep.sbatch on a real single-node Slurm on this machine: munged,
# slurmctld and slurmd on localhost (Debian's slurm-wlm and munge, as root), a tiny spec, and
# checks that every job of it has a line in results.jsonl and a second submission skips them.
# Used by hand and by tests/integration/deploy.rs when PLAHX_TEST_SLURM=1.
#
#   apt-get install -y slurm-wlm munge && deploy/slurm/local-slurm-test.sh target/debug/plahx
set -euo pipefail
BIN="$(cd "$(dirname "${1:?usage: local-slurm-test.sh PATH/TO/plahx}")" && pwd)"
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
command -v slurmctld >/dev/null && command -v munged >/dev/null || { echo "SKIPPED: slurm-wlm or munge not installed"; exit 3; }
[ "$(id -u)" = 0 ] || { echo "SKIPPED: starting slurmctld/slurmd needs root"; exit 3; }
HOST="$(hostname)"
WORK="$(mktemp -d)"
# Stops what this script started (and only that): the Slurm daemons, and munged if it was not
# running before.
trap 'scancel --user=root >/dev/null 2>&1 || true; [ -n "${CTLD:-}" ] && kill $CTLD $SLURMD 2>/dev/null; { [ -n "${STARTED_MUNGED:-}" ] && pkill -x -u munge munged; } || true; rm -rf "$WORK"' EXIT

if ! munge -n >/dev/null 2>&1; then
  [ -s /etc/munge/munge.key ] || mungekey -c -k /etc/munge/munge.key
  mkdir -p /run/munge && chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge
  runuser -u munge -- /usr/sbin/munged
  STARTED_MUNGED=1
fi
if ! sinfo >/dev/null 2>&1; then
  mkdir -p /var/spool/slurmctld /var/spool/slurmd
  cat > /etc/slurm/slurm.conf <<CONF
ClusterName=plahx-test
SlurmctldHost=$HOST
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SlurmUser=root
SlurmdUser=root
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
ReturnToService=2
MpiDefault=none
NodeName=$HOST CPUs=$(nproc) State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP OverSubscribe=YES
CONF
  slurmctld -D >"$WORK/slurmctld.log" 2>&1 & CTLD=$!
  slurmd -D >"$WORK/slurmd.log" 2>&1 & SLURMD=$!
  for _ in $(seq 1 100); do sinfo -h -o %t 2>/dev/null | grep -q idle && break; sleep 0.2; done
fi

cat > "$WORK/spec.toml" <<'SPEC'
planners = ["plahx", "astar"]
seeds = [0]
time_limit = 20
[[generate]]
domain = "blocks"
count = 2
seed = 3
[grid]
population = [4, 8]
SPEC
cd "$WORK"
# A coordinator started without --shm-prefix names its files plahx_coord_*; other tests
# running beside this one use prefixes of their own.
ls /dev/shm | grep '^plahx_coord_' | sort > shm.before || true
for round in 1 2; do
  PATH="$BIN:$PATH" sbatch --wait --nodes=1 --output="$WORK/round$round.log" "$HERE/sweep.sbatch" spec.toml out >/dev/null
done
jobs=$(grep -c '"status":"solved"' out/results.jsonl)
grep -q "0 finished before" round1.log
grep -q "6 finished before, 0 to run" round2.log
[ "$jobs" = 6 ] || { echo "expected 6 solved jobs, got $jobs"; cat round1.log; exit 1; }
# sbatch --wait may return while the last step's processes finish exiting.
for _ in $(seq 1 50); do
  left=$(ls /dev/shm | grep '^plahx_coord_' | sort | comm -13 shm.before - || true)
  [ -z "$left" ] && break
  sleep 0.1
done
[ -z "$left" ] || { echo "shared-memory files left behind in /dev/shm:"; echo "$left"; exit 1; }
echo "ok: 6 jobs through sbatch on a local Slurm, the second submission skipped them all"
