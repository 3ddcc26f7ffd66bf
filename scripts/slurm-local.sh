#!/usr/bin/env bash
# slurm-local.sh start|stop|status DIR: a real single-node Slurm cluster on localhost, for the
# study tests and for trying `ffr study submit --backend slurm` on a workstation.
#
#   start DIR   writes DIR/slurm.conf (this machine's CPUs and memory, proctrack/linuxproc,
#               task/none, no accounting, state and spool under DIR), a fresh MUNGE key, and
#               starts munged, slurmctld and slurmd as root without systemd; waits until the
#               node is idle. Then: export SLURM_CONF=DIR/slurm.conf
#   stop DIR    stops the three daemons (by their pid files in DIR).
#   status DIR  prints sinfo.
#
# Needs root and Debian's slurm-wlm and munge (scripts/setup.sh installs them). Every failure
# prints one line saying what is missing and exits 1, so a test can report why it was skipped.
# Ports: FFR_SLURM_PORT (slurmctld, default 6817) and that + 1 (slurmd).
set -euo pipefail
cmd=${1:-}; dir=${2:-}
die() { echo "slurm-local: $*" >&2; exit 1; }
[ -n "$cmd" ] && [ -n "$dir" ] || die "usage: slurm-local.sh start|stop|status DIR"

stop_daemon() {  # pidfile
  [ -f "$1" ] || return 0
  local pid; pid=$(cat "$1" 2>/dev/null || true)
  if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then
    kill "$pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null || true
  fi
  rm -f "$1"
}

case $cmd in
stop)
  stop_daemon "$dir/slurmd.pid"
  stop_daemon "$dir/slurmctld.pid"
  stop_daemon "$dir/munged.pid"
  exit 0 ;;
status)
  SLURM_CONF=$dir/slurm.conf sinfo
  exit 0 ;;
start) ;;
*) die "unknown command '$cmd': expected start, stop or status" ;;
esac

[ "$(id -u)" -eq 0 ] || die "must run as root (slurmd and munged are started as root)"
for b in munged slurmctld slurmd sinfo sbatch; do
  command -v "$b" >/dev/null 2>&1 || [ -x "/usr/sbin/$b" ] ||
    die "$b not found: install slurm-wlm and munge (bash scripts/setup.sh)"
done
export PATH=$PATH:/usr/sbin
mkdir -p "$dir"
dir=$(cd "$dir" && pwd)
chmod 0700 "$dir"
mkdir -p "$dir/state" "$dir/spool" "$dir/munge"
chmod 0700 "$dir/munge"

# MUNGE: a key of its own, its own socket, run as root (--force: root is not its usual user).
dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
chmod 0400 "$dir/munge/munge.key"
munged --force --key-file="$dir/munge/munge.key" --socket="$dir/munge/munge.socket" \
  --pid-file="$dir/munged.pid" --log-file="$dir/munge/munged.log" \
  --seed-file="$dir/munge/munged.seed" ||
  die "munged did not start (see $dir/munge/munged.log)"

host=$(hostname -s)
cpus=$(nproc)
mem_mb=$(awk '/MemTotal/ {printf "%d", $2 / 1024 * 0.9}' /proc/meminfo)
port=${FFR_SLURM_PORT:-6817}
cat > "$dir/slurm.conf" <<EOF
# Written by scripts/slurm-local.sh: a single-node cluster on localhost.
ClusterName=ffr-local
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
# Finished jobs stay visible to squeue for an hour: without accounting, that is where
# 'ffr study status' reads a cancelled or timed-out task.
MinJobAge=3600
KillWait=5
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$dir/slurm.conf
slurmctld -i || die "slurmctld did not start (see $dir/slurmctld.log)"
slurmd || die "slurmd did not start (see $dir/slurmd.log)"
for _ in $(seq 100); do
  state=$(sinfo -h -N -o %t 2>/dev/null | head -n 1 || true)
  case $state in idle*|mix*|alloc*) echo "slurm-local: node $host up ($cpus CPUs); export SLURM_CONF=$dir/slurm.conf"; exit 0 ;; esac
  sleep 0.2
done
die "node $host did not become idle within 20 s (state '${state:-none}'; see $dir/slurmctld.log and $dir/slurmd.log)"
