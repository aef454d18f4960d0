#!/usr/bin/env bash
# A real Slurm test of `rbcflow sweep --slurm --submit`: a one-node cluster
# on this machine (munged, slurmctld, slurmd with their state under a temp
# folder), a 4-point array of tiny runs submitted through the sweep, waited
# for, then `--collect`ed: 4 rows, all completed. Then one longer point is
# sent SIGTERM through Slurm (`scancel --batch --signal=TERM`, what
# `--signal=B:TERM@120` does before a time limit): it must checkpoint and
# stop (summary `interrupted`), and a second submission must finish it.
#
# Needs root (or sudo) to install Debian's slurm-wlm and munge when absent
# and to run the daemons; where that cannot be done it prints a SKIPPED
# line and exits 0. Usage: tests/slurm/run.sh [path/to/rbcflow]
set -euo pipefail
cd "$(dirname "$0")/../.."
T0=$(date +%s)

skip() {
  echo "=================================================================="
  echo "SKIPPED: tests/slurm/run.sh: $*"
  echo "=================================================================="
  exit 0
}

SUDO=""
if [ "$(id -u)" != 0 ]; then
  if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    SUDO="sudo -n"
  else
    skip "needs root or password-less sudo to run the Slurm daemons"
  fi
fi
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null \
   || ! command -v munged >/dev/null || ! command -v sbatch >/dev/null; then
  echo "installing slurm-wlm and munge (apt-get)"
  if ! { $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive \
         $SUDO apt-get install -y -qq slurm-wlm munge >/dev/null; }; then
    skip "cannot install slurm-wlm and munge with apt-get"
  fi
fi

BIN=${1:-target/release/rbcflow}
if [ ! -x "$BIN" ]; then
  cargo build --release --quiet
fi
BIN=$(realpath "$BIN")

T=$(mktemp -d /tmp/rbcflow-slurm.XXXXXX)
chmod 755 "$T"
PIDS=()
cleanup() {
  set +e
  for p in "${PIDS[@]}"; do $SUDO kill "$p" 2>/dev/null; done
  sleep 1
  for p in "${PIDS[@]}"; do $SUDO kill -9 "$p" 2>/dev/null; done
  if [ "${KEEP:-0}" != 1 ]; then $SUDO rm -rf "$T"; fi
}
trap cleanup EXIT

fail() {
  echo "FAILED: tests/slurm/run.sh: $*"
  for f in "$T"/slurmctld.log "$T"/slurmd.log "$T"/munged.log; do
    [ -f "$f" ] && { echo "--- tail $f"; $SUDO tail -20 "$f"; }
  done
  for f in "$T"/sweep/slurm/*.out; do
    [ -f "$f" ] && { echo "--- $f"; tail -20 "$f"; }
  done
  exit 1
}

wait_for() { # seconds, description, command...
  local limit=$1 what=$2
  shift 2
  local t=0
  until "$@"; do
    sleep 1
    t=$((t + 1))
    [ "$t" -lt "$limit" ] || fail "timed out after ${limit} s waiting for $what"
  done
}

# munge: its own key and socket under $T.
$SUDO dd if=/dev/urandom of="$T/munge.key" bs=1 count=1024 status=none
$SUDO chmod 400 "$T/munge.key"
$SUDO munged --force --key-file="$T/munge.key" --socket="$T/munge.sock" \
  --pid-file="$T/munged.pid" --log-file="$T/munged.log" --seed-file="$T/munge.seed"
wait_for 10 "munged" test -S "$T/munge.sock"
PIDS+=("$($SUDO cat "$T/munged.pid")")

HOST=$(hostname -s)
CPUS=$(nproc)
AVAIL=$(awk '/MemAvailable/ {print int($2 / 1024 * 0.8)}' /proc/meminfo)
mkdir -p "$T/state" "$T/spool"
export SLURM_CONF="$T/slurm.conf"
cat > "$SLURM_CONF" <<EOF
ClusterName=rbcflowtest
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$T/munge.sock
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
SlurmdTimeout=60
NodeName=$HOST CPUs=$CPUS RealMemory=$AVAIL State=UNKNOWN
PartitionName=test Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
$SUDO env SLURM_CONF="$SLURM_CONF" slurmctld -D -c -f "$SLURM_CONF" >"$T/slurmctld.out" 2>&1 &
PIDS+=("$!")
$SUDO env SLURM_CONF="$SLURM_CONF" slurmd -D -f "$SLURM_CONF" -N "$HOST" >"$T/slurmd.out" 2>&1 &
PIDS+=("$!")
node_idle() { sinfo -h -n "$HOST" -o %t 2>/dev/null | grep -q '^idle'; }
wait_for 60 "the node to be idle in sinfo" node_idle
echo "slurm up: $(sinfo -h -o '%P %D %t %c CPUs %m MB')"

# A 4-point sweep of tiny runs (seconds each).
cat > "$T/base.toml" <<'EOF'
[case]
name = "slurm-test"
[channel]
length_um = 25.0
height_um = 10.0
cells_per_um = 3.2
[fluid]
max_velocity_m_s = 0.075
[time]
end_ms = 0.2
output_every_ms = 0.01
[[cell]]
center_um = [5.0, 5.0]
angle_deg = 45.0
bending_multiple = 100.0
EOF
cat > "$T/spec.toml" <<'EOF'
[sweep]
name = "slurm-test"
base_config = "base.toml"
set = ["time.end_ms=0.2"]
[axes]
"cell.0.swelling_ratio" = [0.5, 0.9]
"cell.0.bending_multiple" = [1, 100]
EOF
OUT="$T/sweep"
queue_empty() { [ -z "$(squeue -h -j "$1" 2>/dev/null)" ]; }
ID=$($SUDO env SLURM_CONF="$SLURM_CONF" "$BIN" sweep "$T/spec.toml" --out "$OUT" \
  --slurm --submit) || fail "sweep --slurm --submit"
echo "array job $ID in the queue"
grep -q -- '--array=0-3' "$OUT/sweep.sbatch" || fail "sweep.sbatch lacks --array=0-3"
wait_for 300 "array job $ID to leave the queue" queue_empty "$ID"
$SUDO "$BIN" sweep "$T/spec.toml" --out "$OUT" --collect || fail "--collect"
python3 - "$OUT/table.json" <<'EOF' || fail "the collected table"
import json, sys
rows = json.load(open(sys.argv[1]))["rows"]
assert len(rows) == 4, f"{len(rows)} rows"
bad = [(r["name"], r["status"]) for r in rows if r["status"] != "completed"]
assert not bad, f"not completed: {bad}"
print("collected 4 rows, all completed")
EOF

# SIGTERM through Slurm reaches the run (exec): checkpoint, exit 143; a
# second submission finishes the point.
sed -e 's/slurm-test/slurm-term/' -e 's/time.end_ms=0.2/time.end_ms=5/' \
  -e 's/= \[0.5, 0.9\]/= [0.9]/' -e 's/= \[1, 100\]/= [100]/' "$T/spec.toml" > "$T/term.toml"
OUT2="$T/term"
ID=$($SUDO env SLURM_CONF="$SLURM_CONF" "$BIN" sweep "$T/term.toml" --out "$OUT2" \
  --slurm --submit) || fail "submit the SIGTERM case"
POINT="$OUT2/points/swelling_ratio=0.9,bending_multiple=100"
has_rows() { [ "$({ wc -l < "$POINT/history.csv"; } 2>/dev/null || echo 0)" -gt 5 ]; }
wait_for 120 "the SIGTERM case to write history rows" has_rows
scancel --batch --signal=TERM "$ID"
wait_for 120 "the SIGTERM case to stop" queue_empty "$ID"
grep -q '"status": "interrupted"' "$POINT/summary.json" \
  || fail "after SIGTERM, summary.json is not interrupted: $(grep status "$POINT/summary.json")"
grep -q 'terminated by SIGTERM' "$POINT/summary.json" || fail "the run did not see SIGTERM"
[ -f "$POINT/checkpoint.bin" ] || fail "no checkpoint after SIGTERM"
echo "SIGTERM through Slurm: the point checkpointed and stopped"
ID=$($SUDO env SLURM_CONF="$SLURM_CONF" "$BIN" sweep "$T/term.toml" --out "$OUT2" \
  --slurm --submit) || fail "resubmit the SIGTERM case"
wait_for 300 "the resubmitted point" queue_empty "$ID"
grep -q '"status": "completed"' "$POINT/summary.json" || fail "the resumed point did not complete"
grep -q '"resumed"' "$POINT/summary.json" || fail "the point was not resumed"
echo "resubmitted: the point resumed from its checkpoint and completed"
echo "PASSED: tests/slurm/run.sh in $(( $(date +%s) - T0 )) s"
