#!/usr/bin/env bash
# A sweep through a real single-node Slurm on the loopback: installs
# Debian's slurm-wlm and munge when missing, starts munged, slurmctld and
# slurmd from a temporary directory, submits the 2 x 3 grid of
# docs/examples/beta-v.toml with `loopy sweep --slurm --submit`, and checks
# that the merged results.csv is byte-identical to a local sweep and to a
# by-hand sharded and merged one. Every daemon it starts is stopped by its
# PID when the script ends, failed or not. Needs root (the daemons run as
# root, munged as the munge user). Usage: scripts/slurm-test.sh [LOOPY]
set -euo pipefail
cd "$(dirname "$0")/.."
started=$(date +%s)

if [ "$(id -u)" != 0 ]; then
    echo "slurm-test: needs root (slurmctld and slurmd run as root here)" >&2
    exit 1
fi
if ! command -v slurmctld >/dev/null 2>&1 || ! command -v munged >/dev/null 2>&1; then
    echo "== installing slurm-wlm and munge"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends slurm-wlm munge
fi

loopy=${1:-}
if [ -z "$loopy" ]; then
    cargo build --locked -q -p ring-emulator --bin loopy
    loopy=$PWD/target/debug/loopy
fi
spec=$PWD/docs/examples/beta-v.toml

t=$(mktemp -d /tmp/loopy-slurm.XXXXXX)
chmod 755 "$t"
pids=()
stop_all() {
    local rc=$?
    for p in "${pids[@]}"; do
        kill "$p" 2>/dev/null || true
    done
    for p in "${pids[@]}"; do
        # Bounded: a daemon that ignores SIGTERM gets SIGKILL after 10 s.
        for _ in $(seq 20); do kill -0 "$p" 2>/dev/null || break; sleep 0.5; done
        kill -9 "$p" 2>/dev/null || true
    done
    if [ "$rc" != 0 ]; then
        echo "slurm-test: FAILED; logs:" >&2
        tail -n 20 "$t"/*.log "$t"/slurm/slurm/*.out 2>/dev/null >&2 || true
    fi
    rm -rf "$t"
    exit "$rc"
}
trap stop_all EXIT INT TERM

# Waits up to $1 seconds for the command after it to succeed.
wait_for() {
    local limit=$1
    shift
    local end=$(($(date +%s) + limit))
    until "$@"; do
        if [ "$(date +%s)" -ge "$end" ]; then
            echo "slurm-test: gave up after $limit s waiting for: $*" >&2
            return 1
        fi
        sleep 1
    done
}

# ---- munge: /run/munge for the munge user, a fresh key, munged as munge
mkdir -p /run/munge "$t/munge"
chown munge:munge /run/munge "$t/munge"
chmod 755 /run/munge
chmod 700 "$t/munge"
if munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; then
    echo "== munged already answers on /run/munge; using it"
else
    dd if=/dev/urandom of="$t/munge/munge.key" bs=1024 count=1 status=none
    chown munge:munge "$t/munge/munge.key"
    chmod 400 "$t/munge/munge.key"
    runuser -u munge -- munged --foreground --force \
        --key-file="$t/munge/munge.key" \
        --log-file="$t/munge/munged.log" \
        --seed-file="$t/munge/munged.seed" \
        --pid-file="$t/munge/munged.pid" >"$t/munged.log" 2>&1 &
    pids+=($!)
    wait_for 20 sh -c 'munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1'
fi

# ---- slurm: one node on the loopback, state in $t
mem=$(awk '/^MemTotal:/ { printf "%d", $2 / 1024 * 0.9 }' /proc/meminfo)
mkdir -p "$t/state" "$t/spool"
export SLURM_CONF=$t/slurm.conf
cat >"$SLURM_CONF" <<EOF
ClusterName=loopytest
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$t/state
SlurmdSpoolDir=$t/spool
SlurmctldPidFile=$t/slurmctld.pid
SlurmdPidFile=$t/slurmd.pid
SlurmctldLogFile=$t/slurmctld.log
SlurmdLogFile=$t/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
MpiDefault=none
ReturnToService=2
NodeName=localhost NodeAddr=127.0.0.1 CPUs=2 RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -i -f "$SLURM_CONF" >"$t/slurmctld.stderr.log" 2>&1 &
pids+=($!)
slurmd -D -N localhost -f "$SLURM_CONF" >"$t/slurmd.stderr.log" 2>&1 &
pids+=($!)
node_idle() {
    local state
    state=$(sinfo -h -N -n localhost -o %t 2>/dev/null || true)
    case "$state" in
        idle*) return 0 ;;
        down* | drain* | unk*) scontrol update nodename=localhost state=resume >/dev/null 2>&1 || true ;;
    esac
    return 1
}
wait_for 60 node_idle
echo "== slurm node idle after $(($(date +%s) - started)) s"

# ---- the same sweep three ways
"$loopy" sweep "$spec" --out "$t/local" --jobs 2 >/dev/null
"$loopy" sweep "$spec" --out "$t/hand/0" --shard 0/2 --jobs 2 >/dev/null
"$loopy" sweep "$spec" --out "$t/hand/1" --shard 1/2 --jobs 2 >/dev/null
"$loopy" merge "$t/hand/0" "$t/hand/1" --out "$t/hand/merged" >/dev/null
out=$("$loopy" sweep "$spec" --out "$t/slurm" --slurm --submit --time 00:05:00 --mem 200M)
echo "$out"
merge_job=$(echo "$out" | sed -n 's/.*merge job \([0-9]*\).*/\1/p')
[ -n "$merge_job" ] || { echo "slurm-test: no merge job id in: $out" >&2; exit 1; }
job_done() { ! squeue -h -j "$merge_job" 2>/dev/null | grep -q .; }
wait_for 300 job_done
test -f "$t/slurm/merged/results.csv" || {
    echo "slurm-test: the merge job wrote no results.csv" >&2
    exit 1
}
rows=$(($(wc -l <"$t/local/results.csv") - 1))
[ "$rows" = 6 ] || { echo "slurm-test: $rows rows, want 6" >&2; exit 1; }
cmp "$t/local/results.csv" "$t/hand/merged/results.csv"
cmp "$t/local/results.csv" "$t/slurm/merged/results.csv"
echo "== slurm-test: local, sharded by hand and Slurm results.csv identical ($rows runs) in $(($(date +%s) - started)) s"
