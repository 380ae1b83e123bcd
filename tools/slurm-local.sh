#!/usr/bin/env bash
# A single-node Slurm cluster on localhost, all of its state in one folder,
# to try tools/slurm-sweep.sh on (CI does: .ci/run). Needs root and Debian's
# slurmctld, slurmd, slurm-client and munge (installed when missing).
#
#   tools/slurm-local.sh up DIR     # start munged, slurmctld and slurmd; prints `export SLURM_CONF=…`
#   tools/slurm-local.sh down DIR   # cancel the cluster's jobs, stop the three daemons it started
#
# Nothing outside DIR is touched: its own slurm.conf (free ports, state,
# spool, logs and PID files in DIR), its own munge key and socket. So it
# runs beside a site's Slurm, and two of them beside each other. The
# daemons' logs: DIR/log/. Stopped by the PIDs they wrote, never by name.
set -euo pipefail
me=slurm-local.sh
(( $# == 2 )) || { echo "usage: $0 up|down DIR" >&2; exit 2; }
cmd=$1
dir=$(realpath -m "$2")
conf=$dir/slurm.conf

stop() { # PID file: TERM, then KILL after 10 s
  [[ -s $1 ]] || return 0
  local pid
  pid=$(cat "$1")
  kill "$pid" 2>/dev/null || { rm -f "$1"; return 0; }
  for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  kill -0 "$pid" 2>/dev/null && kill -9 "$pid" 2>/dev/null
  rm -f "$1"
}

case $cmd in
  up)
    (( EUID == 0 )) || { echo "$me: needs root (slurmd runs the jobs as their users)" >&2; exit 1; }
    if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
      apt-get update -qq
      DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        slurmctld slurmd slurm-client munge > /dev/null
    fi
    [[ ! -e $conf ]] || { echo "$me: $dir already holds a cluster: bring it down first" >&2; exit 1; }
    mkdir -p "$dir"/{munge,state,spool,log}
    # munged wants its own folder closed to others, and its socket reachable.
    chmod 755 "$dir" "$dir/munge"
    mungekey --create --keyfile="$dir/munge/munge.key"
    munged --force --socket="$dir/munge/socket" --key-file="$dir/munge/munge.key" \
      --log-file="$dir/log/munged.log" --pid-file="$dir/munge/munged.pid" --seed-file="$dir/munge/seed"
    read -r ctld_port slurmd_port < <(python3 -c '
import socket
ss = [socket.socket() for _ in range(2)]
for s in ss: s.bind(("127.0.0.1", 0))
print(*(s.getsockname()[1] for s in ss))')
    cpus=$(nproc)
    memory=$(( $(sed -n 's/^MemTotal: *\([0-9]*\) kB/\1/p' /proc/meminfo) / 1024 * 9 / 10 ))
    cat > "$conf" <<EOF
ClusterName=wirecal-local
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/socket
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
# Finished jobs stay visible to scontrol for 10 minutes (no accounting database here).
MinJobAge=600
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
    /usr/sbin/slurmctld -f "$conf"
    /usr/sbin/slurmd -f "$conf" -N localhost
    export SLURM_CONF=$conf
    for _ in $(seq 100); do
      [[ $(sinfo --noheader --format=%t 2>/dev/null) == idle ]] && break
      sleep 0.2
    done
    [[ $(sinfo --noheader --format=%t 2>/dev/null) == idle ]] ||
      { echo "$me: the node did not come up idle (logs in $dir/log)" >&2; "$0" down "$dir"; exit 1; }
    echo "export SLURM_CONF=$conf" ;;
  down)
    if [[ -e $conf ]] && [[ -s $dir/slurmctld.pid ]]; then
      export SLURM_CONF=$conf
      # The cluster's own jobs only: this SLURM_CONF reaches no other controller.
      scancel --user="$(id -un)" 2>/dev/null || true
      for _ in $(seq 50); do [[ -z $(squeue --noheader 2>/dev/null) ]] && break; sleep 0.2; done
    fi
    stop "$dir/slurmd.pid"
    stop "$dir/slurmctld.pid"
    stop "$dir/munge/munged.pid"
    rm -f "$conf" ;;
  *) echo "usage: $0 up|down DIR" >&2; exit 2 ;;
esac
