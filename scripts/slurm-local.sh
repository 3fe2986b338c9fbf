#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for the sweep tests and for trying
# `ipp sweep run --backend slurm` on a workstation: Debian's slurm-wlm and munge,
# daemons started without systemd, process tracking without cgroups, no accounting.
#
#   scripts/slurm-local.sh start    install the packages when missing (apt-get, as root),
#                                   write the config, start munged, slurmctld and slurmd
#   scripts/slurm-local.sh stop     stop slurmctld and slurmd (munged, a system daemon, keeps running)
#   scripts/slurm-local.sh status   the daemons and the node as Slurm sees it
#
# Config, state and logs live in $SLURM_LOCAL_DIR (default: .slurm-local/ in the
# repository). Run as root (slurmd must be able to start jobs as any user).
# Every command is idempotent: start on a running cluster and stop on a stopped one
# do nothing.
set -euo pipefail

repo="$(cd "$(dirname "$0")/.." && pwd)"
dir="${SLURM_LOCAL_DIR:-$repo/.slurm-local}"
conf="$dir/slurm.conf"
node="$(hostname -s)"

die() { echo "slurm-local: $*" >&2; exit 1; }

# Whether the daemon whose pid file is $1 runs.
running() { [ -f "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

install_packages() {
    command -v slurmctld >/dev/null && command -v munged >/dev/null && return
    command -v apt-get >/dev/null || die "slurm-wlm and munge are missing and apt-get is not available: install them by hand"
    echo "slurm-local: installing slurm-wlm and munge"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null \
        || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null; } \
        || die "apt-get could not install slurm-wlm and munge"
}

start_munge() {
    if [ ! -s /etc/munge/munge.key ]; then
        mkdir -p /etc/munge
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    fi
    chown munge:munge /etc/munge/munge.key
    chmod 400 /etc/munge/munge.key
    mkdir -p /run/munge /var/log/munge /var/lib/munge
    chown munge:munge /run/munge /var/log/munge /var/lib/munge
    if ! munge -n >/dev/null 2>&1; then
        su -s /bin/sh munge -c munged || die "munged did not start (see /var/log/munge/munged.log)"
        for _ in $(seq 50); do munge -n >/dev/null 2>&1 && return; sleep 0.1; done
        die "munged does not answer (see /var/log/munge/munged.log)"
    fi
}

write_config() {
    mkdir -p "$dir/state" "$dir/spool" "$dir/log"
    cat >"$conf" <<EOF
# Written by scripts/slurm-local.sh: a one-node cluster on localhost.
ClusterName=local
SlurmctldHost=$node
SlurmUser=root
SlurmctldPort=6817
SlurmdPort=6818
AuthType=auth/munge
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
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SchedulerType=sched/backfill
MinJobAge=300
NodeName=$node CPUs=$(nproc) State=UNKNOWN
PartitionName=local Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
}

start() {
    [ "$(id -u)" -eq 0 ] || die "start needs root (slurmd starts jobs as their users)"
    install_packages
    start_munge
    write_config
    running "$dir/slurmctld.pid" || slurmctld -f "$conf" || die "slurmctld did not start (see $dir/log/slurmctld.log)"
    running "$dir/slurmd.pid" || slurmd -f "$conf" || die "slurmd did not start (see $dir/log/slurmd.log)"
    for _ in $(seq 100); do
        if SLURM_CONF="$conf" sinfo --noheader -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
            echo "slurm-local: up; export SLURM_CONF=$conf"
            return
        fi
        sleep 0.2
    done
    die "the node did not come up (see $dir/log/)"
}

stop() {
    local pid
    for daemon in slurmd slurmctld; do
        if running "$dir/$daemon.pid"; then
            pid="$(cat "$dir/$daemon.pid")"
            kill "$pid"
            for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        fi
    done
    echo "slurm-local: stopped"
}

status() {
    local up=0
    for daemon in slurmctld slurmd; do
        if running "$dir/$daemon.pid"; then echo "$daemon: running"; else echo "$daemon: stopped"; up=1; fi
    done
    [ "$up" -eq 0 ] && SLURM_CONF="$conf" sinfo
    return "$up"
}

case "${1:-}" in
    start) start ;;
    stop) stop ;;
    status) status ;;
    *) die "usage: $0 start|stop|status" ;;
esac
