#!/usr/bin/env bash
# A real one-node SLURM cluster on this machine, for testing the SLURM profile
# (tests/test_infra.py; docs/infrastructure.md).
#
#   scripts/slurm_local.sh          install (if missing), configure, start; wait until idle
#   scripts/slurm_local.sh stop     stop slurmd, slurmctld and munged
#   scripts/slurm_local.sh status   print sinfo (exit 1 if the controller does not answer)
#
# Run as root on Debian/Ubuntu (apt-get). Idempotent: a cluster that already answers with
# this configuration is left running; a changed configuration restarts the daemons.
# No systemd is needed: the daemons are started directly and stopped by their pid files.
#
# The cluster: one node (this host, `hostname -s`, at 127.0.0.1) with the CPUs, sockets,
# cores and memory that `slurmd -C` reads off the machine, one partition `debug`
# (Default=YES), no accounting storage (so `sacct` answers "Slurm accounting storage is
# disabled" and Snakemake's SLURM plugin must be told `--slurm-status-command squeue`),
# proctrack/linuxproc and task/none (no cgroups: works in containers), MinJobAge=3600 so
# that `squeue` still lists a finished job for an hour: the plugin needs at least 3 x its
# status-check interval (the usual 600 would do for it), and tests/test_infra.py checks
# the state of every job of a run after the run, which can take over 10 minutes.
set -euo pipefail

CONF_DIR=/etc/slurm
CONF=$CONF_DIR/slurm.conf
STATE=/var/lib/slurm-local
LOGS=/var/log/slurm-local
RUN=/run/slurm-local
PARTITION=${SLURM_LOCAL_PARTITION:-debug}
WAIT_S=${SLURM_LOCAL_WAIT_S:-120}

log() { echo "slurm_local: $*" >&2; }

need_root() {
    if [[ $(id -u) -ne 0 ]]; then
        log "must run as root"
        exit 2
    fi
}

# Signal one daemon by the pid in its pid file (only a process we started), wait for it.
stop_pidfile() {
    local name=$1 pidfile=$2 pid
    [[ -f $pidfile ]] || return 0
    pid=$(cat "$pidfile" 2>/dev/null || true)
    if [[ -n $pid ]] && kill -0 "$pid" 2>/dev/null; then
        kill -TERM "$pid" 2>/dev/null || true
        for _ in $(seq 1 50); do
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.2
        done
        if kill -0 "$pid" 2>/dev/null; then
            log "$name (pid $pid) ignored SIGTERM; sending SIGKILL"
            kill -KILL "$pid" 2>/dev/null || true
        fi
        log "stopped $name (pid $pid)"
    fi
    rm -f "$pidfile"
}

stop_all() {
    stop_pidfile slurmd "$RUN/slurmd.pid"
    stop_pidfile slurmctld "$RUN/slurmctld.pid"
    stop_pidfile munged /run/munge/munged.pid
}

install_packages() {
    # Debian's munge and slurm-wlm (22.05 on bookworm; 15 s here, about 90 s elsewhere on
    # a fresh machine); nothing to do when they are installed.
    bash "$(dirname "$0")/install_infra_packages.sh" munge slurm-wlm slurm-client
}

start_munge() {
    if [[ ! -s /etc/munge/munge.key ]]; then
        log "creating /etc/munge/munge.key"
        if command -v mungekey >/dev/null 2>&1; then
            mungekey --create --keyfile=/etc/munge/munge.key
        else
            dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 status=none
        fi
    fi
    chown munge:munge /etc/munge/munge.key 2>/dev/null || true
    chmod 0400 /etc/munge/munge.key
    mkdir -p /run/munge /var/log/munge /var/lib/munge
    chown munge:munge /run/munge /var/log/munge /var/lib/munge 2>/dev/null || true
    chmod 0755 /run/munge
    if munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; then
        return 0
    fi
    stop_pidfile munged /run/munge/munged.pid
    rm -f /run/munge/munge.socket.2 /run/munge/munge.socket.2.lock
    log "starting munged"
    if id munge >/dev/null 2>&1; then
        runuser -u munge -- /usr/sbin/munged
    else
        /usr/sbin/munged --force
    fi
    for _ in $(seq 1 50); do
        munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1 && return 0
        sleep 0.2
    done
    log "munged does not answer"
    exit 1
}

# Sets CHANGED=1 when slurm.conf was (re)written, 0 when it already said the same.
write_conf() {
    # The node line as slurmd itself reads the hardware (CPUs, Boards, Sockets, Cores,
    # Threads, RealMemory), so that slurmd registers without "low socket*core*thread count"
    # or "low RealMemory" and the node is not drained. The host name must be the short
    # name slurmd finds for itself.
    local host node_line mem
    host=$(hostname -s)
    node_line=$(slurmd -C | head -n1)
    [[ $node_line == NodeName=* ]] || { log "unexpected 'slurmd -C' output: $node_line"; exit 1; }
    # Leave 5% of the memory to the system (slurmd drains a node whose RealMemory exceeds
    # what it finds).
    mem=$(sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p' <<<"$node_line")
    node_line=$(sed "s/RealMemory=[0-9]*/RealMemory=$((mem * 95 / 100))/" <<<"$node_line")
    node_line=$(sed "s/^NodeName=[^ ]*/NodeName=$host NodeAddr=127.0.0.1/" <<<"$node_line")
    mkdir -p "$CONF_DIR" "$STATE/ctld" "$STATE/d" "$LOGS" "$RUN"
    local tmp
    tmp=$(mktemp)
    cat >"$tmp" <<EOF
# Written by deepdispatch scripts/slurm_local.sh: a one-node test cluster on localhost.
ClusterName=local
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
ReturnToService=2
MinJobAge=3600
SlurmctldPidFile=$RUN/slurmctld.pid
SlurmdPidFile=$RUN/slurmd.pid
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/d
SlurmctldLogFile=$LOGS/slurmctld.log
SlurmdLogFile=$LOGS/slurmd.log
SlurmctldTimeout=60
SlurmdTimeout=60
InactiveLimit=0
KillWait=10
Waittime=0
SchedulerType=sched/backfill
$node_line State=UNKNOWN
PartitionName=$PARTITION Nodes=$host Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
EOF
    CHANGED=0
    if [[ -f $CONF ]] && cmp -s "$tmp" "$CONF"; then
        rm -f "$tmp"
        return 0
    fi
    CHANGED=1
    mv "$tmp" "$CONF"
    chmod 0644 "$CONF"
    log "wrote $CONF"
    return 0
}

node_state() {
    sinfo --noheader --partition="$PARTITION" --format=%T 2>/dev/null | head -n1
}

start_slurm() {
    local changed=$1
    if [[ $changed == 1 ]]; then
        stop_pidfile slurmd "$RUN/slurmd.pid"
        stop_pidfile slurmctld "$RUN/slurmctld.pid"
    fi
    if ! scontrol ping 2>/dev/null | grep -q UP; then
        stop_pidfile slurmctld "$RUN/slurmctld.pid"
        log "starting slurmctld"
        slurmctld
    fi
    local pid
    pid=$(cat "$RUN/slurmd.pid" 2>/dev/null || true)
    if [[ -z $pid ]] || ! kill -0 "$pid" 2>/dev/null; then
        log "starting slurmd"
        slurmd
    fi
    local state t0=$SECONDS
    while true; do
        state=$(node_state)
        case $state in
            idle | mixed | allocated | completing) break ;;
            down* | drain* | drained*)
                # e.g. left DOWN by an earlier run that stopped slurmd first
                scontrol update NodeName="$(hostname -s)" State=RESUME 2>/dev/null || true ;;
        esac
        if (( SECONDS - t0 > WAIT_S )); then
            log "node not idle after ${WAIT_S} s (state: '${state}'); logs in $LOGS"
            tail -n 20 "$LOGS/slurmctld.log" "$LOGS/slurmd.log" >&2 || true
            exit 1
        fi
        sleep 1
    done
    # A restarted slurmctld recovers the node's last state (idle) from its state files
    # before slurmd has registered again: prove the cluster runs a job.
    if ! timeout 60 srun --partition="$PARTITION" --nodes=1 --ntasks=1 --time=1 --quiet true; then
        log "a test job (srun true) did not run; logs in $LOGS"
        tail -n 20 "$LOGS/slurmctld.log" "$LOGS/slurmd.log" >&2 || true
        exit 1
    fi
    log "cluster up: partition $PARTITION, node $(hostname -s) $state, a test job ran"
}

case ${1:-start} in
    start)
        need_root
        install_packages
        start_munge
        write_conf
        start_slurm "$CHANGED"
        sinfo
        ;;
    stop)
        need_root
        stop_all
        ;;
    status)
        scontrol ping | grep -q UP || { log "slurmctld does not answer"; exit 1; }
        sinfo
        ;;
    *)
        echo "usage: $0 [start|stop|status]" >&2
        exit 2
        ;;
esac
