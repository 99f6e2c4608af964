#!/usr/bin/env bash
# A throwaway single-node Slurm on this host, for the Slurm campaign test and for trying the
# --slurm path by hand: munged (its own key), slurmctld and slurmd as root, no systemd, every
# file under one state directory. Needs Debian's munge, slurmctld, slurmd and slurm-client.
#
#   scripts/slurm_local.sh start STATE_DIR   start the three daemons, wait until the node is idle
#   scripts/slurm_local.sh stop STATE_DIR    stop what start started (by the pids it recorded)
#   scripts/slurm_local.sh env STATE_DIR     print the export line the clients need (SLURM_CONF)
#   scripts/slurm_local.sh diag STATE_DIR    print the daemons' logs and `scontrol show job`
#
# Ports default to 16817 (slurmctld) and 16818 (slurmd); set PLUMB_SLURM_PORT_BASE to move them.
set -euo pipefail

usage() { sed -n '2,12p' "$0" >&2; exit 2; }
[ $# -eq 2 ] || usage
cmd="$1"
state="$2"

need() {
    for b in "$@"; do
        if ! command -v "$b" >/dev/null 2>&1 && [ ! -x "/usr/sbin/$b" ]; then
            echo "slurm_local: $b not found (apt-get install munge slurmctld slurmd slurm-client)" >&2
            exit 1
        fi
    done
}
sbin() { if command -v "$1" >/dev/null 2>&1; then command -v "$1"; else echo "/usr/sbin/$1"; fi; }

# Waits up to $1 seconds for the command after it to succeed.
wait_for() {
    local limit="$1"; shift
    local t=0
    until "$@" >/dev/null 2>&1; do
        t=$((t + 1))
        if [ "$t" -gt $((limit * 10)) ]; then return 1; fi
        sleep 0.1
    done
}

start() {
    need munged mungekey slurmctld slurmd sinfo scontrol sbatch
    if [ "$(id -u)" -ne 0 ]; then echo "slurm_local: start needs root (slurmd runs jobs)" >&2; exit 1; fi
    mkdir -p "$state"
    state="$(cd "$state" && pwd)"
    chmod 0755 "$state"
    mkdir -p "$state"/{munge,ctld,spool,log}
    chmod 0700 "$state/munge"
    local base="${PLUMB_SLURM_PORT_BASE:-16817}"
    local host
    host="$(hostname -s)"
    # RealMemory as slurmd measures it; CPUs fixed at 2 (config_overrides: no drain on mismatch).
    local mem
    mem="$("$(sbin slurmd)" -C | sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p' | head -1)"
    [ -n "$mem" ] || mem=1000

    "$(sbin mungekey)" --create --keyfile="$state/munge/munge.key" --force >/dev/null 2>&1 ||
        dd if=/dev/urandom of="$state/munge/munge.key" bs=1024 count=1 status=none
    chmod 0400 "$state/munge/munge.key"
    "$(sbin munged)" --force --key-file="$state/munge/munge.key" \
        --socket="$state/munge/munge.socket" --pid-file="$state/munge/munged.pid" \
        --seed-file="$state/munge/munged.seed" --log-file="$state/log/munged.log"
    wait_for 10 test -S "$state/munge/munge.socket" || { echo "slurm_local: munged did not start" >&2; exit 1; }

    cat > "$state/slurm.conf" <<CONF
# Written by scripts/slurm_local.sh: one node, no accounting, everything under $state.
ClusterName=plumbtest
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$base
SlurmdPort=$((base + 1))
AuthType=auth/munge
AuthInfo=socket=$state/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/spool
SlurmctldPidFile=$state/slurmctld.pid
SlurmdPidFile=$state/slurmd.pid
SlurmctldLogFile=$state/log/slurmctld.log
SlurmdLogFile=$state/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
MpiDefault=none
SwitchType=switch/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
ReturnToService=2
SlurmdParameters=config_overrides
KillWait=2
MinJobAge=600
InactiveLimit=0
MessageTimeout=20
NodeName=$host CPUs=2 RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
    export SLURM_CONF="$state/slurm.conf"
    "$(sbin slurmctld)" -f "$SLURM_CONF" -i
    wait_for 20 scontrol ping || { echo "slurm_local: slurmctld does not answer" >&2; diag; exit 1; }
    "$(sbin slurmd)" -f "$SLURM_CONF"
    # The node registers, then turns idle.
    if ! wait_for 30 bash -c "sinfo -h -n $host -o %t | grep -q '^idle'"; then
        echo "slurm_local: node $host did not become idle" >&2
        diag
        exit 1
    fi
    echo "slurm_local: up, export SLURM_CONF=$SLURM_CONF"
}

stop_pidfile() {
    local f="$1"
    [ -f "$f" ] || return 0
    local pid
    pid="$(cat "$f" 2>/dev/null || true)"
    [ -n "$pid" ] || return 0
    kill "$pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || { rm -f "$f"; return 0; }; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null || true
    rm -f "$f"
}

stop() {
    [ -d "$state" ] || return 0
    stop_pidfile "$state/slurmd.pid"
    stop_pidfile "$state/slurmctld.pid"
    stop_pidfile "$state/munge/munged.pid"
}

diag() {
    export SLURM_CONF="$state/slurm.conf"
    echo "---- scontrol show job" >&2
    scontrol show job >&2 2>&1 || true
    echo "---- sinfo" >&2
    sinfo -N -l >&2 2>&1 || true
    for f in slurmctld slurmd munged; do
        echo "---- $state/log/$f.log (last 60 lines)" >&2
        tail -n 60 "$state/log/$f.log" >&2 2>/dev/null || true
    done
}

case "$cmd" in
    start) start ;;
    stop) stop ;;
    env) echo "export SLURM_CONF=$(cd "$state" && pwd)/slurm.conf" ;;
    diag) diag ;;
    *) usage ;;
esac
