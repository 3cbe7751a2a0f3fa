#!/bin/bash
# A private single-node Slurm cluster on loopback, for trying eval.sbatch on one machine and for
# the Slurm test: its own munge key and socket, slurmctld and slurmd of this user, every file in
# DIR (Debian's slurmctld, slurmd, slurm-client and munge).
#
#   station/slurm/local-cluster.sh start DIR [CPUS]   # then: export SLURM_CONF=DIR/slurm.conf
#   station/slurm/local-cluster.sh stop DIR
set -euo pipefail

usage="usage: local-cluster.sh start DIR [CPUS] | stop DIR"
command=${1:?$usage}
dir=${2:?$usage}

# a TCP port nothing listens on
free_port() {
  local port
  for _ in $(seq 1 50); do
    port=$((20000 + RANDOM % 40000))
    if ! (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null; then
      echo "$port"
      return
    fi
  done
  echo "local-cluster.sh: no free port found" >&2
  exit 1
}

stop() {
  [ -f "$dir/slurm.conf" ] && SLURM_CONF=$dir/slurm.conf scontrol shutdown >/dev/null 2>&1 || true
  for pid_file in slurmd.pid slurmctld.pid munged.pid; do
    if [ -f "$dir/$pid_file" ]; then
      kill "$(cat "$dir/$pid_file")" 2>/dev/null || true
      rm -f "$dir/$pid_file"
    fi
  done
}

start() {
  local cpus=${1:-$(nproc)} user
  user=$(id -un)
  for tool in munged slurmctld slurmd sbatch sinfo; do
    if ! command -v "$tool" >/dev/null && [ ! -x "/usr/sbin/$tool" ]; then
      echo "local-cluster.sh: $tool is missing (Debian: slurmctld slurmd slurm-client munge)" >&2
      exit 1
    fi
  done
  mkdir -p "$dir/state" "$dir/spool" "$dir/log"
  dir=$(cd "$dir" && pwd)
  chmod 711 "$dir"
  # munge: a key of our own, a socket in DIR
  (umask 077 && head -c 1024 /dev/urandom > "$dir/munge.key")
  /usr/sbin/munged --force --socket="$dir/munge.sock" --key-file="$dir/munge.key" \
    --pid-file="$dir/munged.pid" --log-file="$dir/log/munged.log" --seed-file="$dir/munged.seed"
  cat > "$dir/slurm.conf" <<CONF
ClusterName=tra
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
AuthInfo=socket=$dir/munge.sock
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
MinJobAge=600
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=tra Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
  export SLURM_CONF=$dir/slurm.conf
  /usr/sbin/slurmctld -c -i
  /usr/sbin/slurmd -N localhost
  for _ in $(seq 1 60); do
    if sinfo -h -o %T 2>/dev/null | grep -qx idle; then
      echo "SLURM_CONF=$dir/slurm.conf"
      return
    fi
    sleep 0.5
  done
  echo "local-cluster.sh: the node did not come up; see $dir/log" >&2
  stop
  exit 1
}

case "$command" in
  start) start "${3:-}" ;;
  stop) stop ;;
  *) echo "$usage" >&2; exit 2 ;;
esac
