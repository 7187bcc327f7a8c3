#!/usr/bin/env bash
# A one-node Slurm cluster on 127.0.0.1 for the tests, from Debian's slurm-wlm and munge, run as
# root in a private state folder (no systemd, no cgroups, no accounting database):
#   slurm_cluster.sh start DIR   starts munged, slurmctld and slurmd; prints `export SLURM_CONF=...`
#   slurm_cluster.sh stop DIR    stops them (and any job they still run), leaves DIR's logs
# Ports are picked free at start; CPUs is this machine's core count.
set -euo pipefail

command_name=${1:?usage: slurm_cluster.sh start|stop DIR}
dir=$(realpath -m "${2:?usage: slurm_cluster.sh start|stop DIR}")

stop_cluster() {
  # Jobs first, while the controller can still cancel them.
  if [ -f "$dir/slurmctld.pid" ] && [ -f "$dir/slurm.conf" ]; then
    SLURM_CONF="$dir/slurm.conf" scancel --quiet --full -u "$(id -un)" 2>/dev/null || true
    sleep 1
  fi
  for name in slurmd slurmctld munged; do
    if [ -f "$dir/$name.pid" ]; then
      pid=$(cat "$dir/$name.pid")
      kill "$pid" 2>/dev/null || true
      for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
      kill -9 "$pid" 2>/dev/null || true
      rm -f "$dir/$name.pid"
    fi
  done
  # Whatever the cluster's jobs left behind: processes of a Slurm job (SLURM_JOB_ID) started with
  # this cluster's configuration.
  for p in /proc/[0-9]*; do
    env_text=$( { tr '\0' '\n' < "$p/environ"; } 2>/dev/null) || continue
    if grep -qx "SLURM_CONF=$dir/slurm.conf" <<< "$env_text" && grep -q "^SLURM_JOB_ID=" <<< "$env_text"; then
      kill -9 "${p#/proc/}" 2>/dev/null || true
    fi
  done
}

# A TCP port no socket here uses (listening or connected), below the kernel's ephemeral range: the
# tests that run beside this cluster take their outgoing connections' ports from that range, and a
# port taken between the check and slurmctld's bind is a controller that never starts.
free_port() {
  local low high port
  read -r low high < /proc/sys/net/ipv4/ip_local_port_range
  [ "$low" -gt 11000 ] || low=61000
  for _ in $(seq 200); do
    port=$((10000 + RANDOM % (low - 10000)))
    if [ -z "$(ss -Htan "sport = :$port")" ]; then echo "$port"; return; fi
  done
  echo "no free port found" >&2
  return 1
}

if [ "$command_name" = stop ]; then
  stop_cluster
  exit 0
fi
[ "$command_name" = start ] || { echo "usage: slurm_cluster.sh start|stop DIR" >&2; exit 2; }
[ "$(id -u)" -eq 0 ] || { echo "slurm_cluster.sh: the test cluster runs as root" >&2; exit 1; }
for tool in munged slurmctld slurmd sbatch squeue scontrol; do
  command -v "$tool" >/dev/null || { echo "slurm_cluster.sh: $tool is missing (bash scripts/install_deps.sh --test installs slurm-wlm and munge)" >&2; exit 1; }
done

mkdir -p "$dir"/{munge,ctld,spool,log}
chmod 700 "$dir/munge"
host=$(hostname -s)
cpus=$(nproc)

# munge: a private key and socket.
head -c 1024 /dev/urandom > "$dir/munge/munge.key"
chmod 400 "$dir/munge/munge.key"
munged --socket "$dir/munge/munge.sock" --key-file "$dir/munge/munge.key" --pid-file "$dir/munged.pid" \
  --log-file "$dir/log/munged.log" --seed-file "$dir/munge/munge.seed" --force

ctld_port=$(free_port)
slurmd_port=$(free_port)
cat > "$dir/slurm.conf" <<CONF
ClusterName=segnavtest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.sock
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$dir/ctld
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SwitchType=switch/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
MinJobAge=300
JobRequeue=1
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
CONF

export SLURM_CONF="$dir/slurm.conf"
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"

# Ready: the node is idle in the partition, within 30 s (each sinfo bounded: without a controller
# it waits for one), unless the controller has already given up.
deadline=$((SECONDS + 30))
while [ "$SECONDS" -lt "$deadline" ]; do
  if timeout 5 sinfo -h -N -o "%t" 2>/dev/null | grep -q "idle"; then
    echo "export SLURM_CONF=$SLURM_CONF"
    exit 0
  fi
  grep -q "fatal:" "$dir/log/slurmctld.log" 2>/dev/null && break
  sleep 0.2
done
echo "slurm_cluster.sh: the node did not come up idle in 30 s; logs in $dir/log" >&2
sinfo -N >&2 || true
tail -20 "$dir/log/slurmctld.log" "$dir/log/slurmd.log" >&2 || true
stop_cluster
exit 1
