#!/usr/bin/env bash
# Runs every cargo-fuzz target for SECONDS each (default 60), one after the
# other, from its committed seeds (crates/<crate>/seeds/<target>) and the
# corpus it grew before (crates/<crate>/corpus/<target>, not committed).
# Stops at the first crash; libFuzzer leaves the input in
# crates/<crate>/artifacts/<target>/. Prints exec/s per target.
# SECONDS = 0 builds each target and runs its seeds once (CI).
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]    e.g. scripts/fuzz.sh 600 cell bus
#
# Needs a nightly toolchain (installed if rustup can) and cargo-fuzz
# (installed if missing: about 40 s). No sanitizer: the fuzzed crates
# forbid unsafe code, and AddressSanitizer would halve the speed.
set -euo pipefail
cd "$(dirname "$0")/.."

secs=${1:-60}
shift || true
case $secs in '' | *[!0-9]*)
    echo "usage: scripts/fuzz.sh [SECONDS] [TARGET...]" >&2
    exit 2
    ;;
esac

# crate:target, in the order they run.
all=(fuzz-cell:frame_decoder fuzz-cell:cell fuzz-dynamixel:decoder fuzz-dynamixel:device fuzz-dynamixel:bus
    fuzz-recording:trace fuzz-recording:vicon fuzz-recording:c3d fuzz-recording:goals fuzz-recording:body fuzz-recording:faults)
runs=()
if [ $# -eq 0 ]; then
    runs=("${all[@]}")
else
    for want in "$@"; do
        found=""
        for r in "${all[@]}"; do
            if [ "${r#*:}" = "$want" ]; then runs+=("$r"); found=1; fi
        done
        if [ -z "$found" ]; then
            echo "fuzz.sh: no target $want (targets: ${all[*]#*:})" >&2
            exit 2
        fi
    done
fi

if ! cargo +nightly --version >/dev/null 2>&1; then
    echo "== installing the nightly toolchain"
    rustup toolchain install nightly --profile minimal
fi
if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
    echo "== installing cargo-fuzz"
    cargo install cargo-fuzz --locked
fi

# One target directory for every crate: libFuzzer and the shared
# dependencies build once. Running the seeds once needs no optimised build:
# the dev profile (with overflow checks) builds all eleven targets in about
# 3 minutes on 2 cores, where the release build took about 9.
profile=""
if [ "$secs" = 0 ]; then profile=--dev; fi
target_dir=$PWD/target/fuzz
summary=()
for r in "${runs[@]}"; do
    crate=${r%%:*} target=${r#*:}
    log=$(mktemp)
    if [ "$secs" = 0 ]; then
        echo "== $crate $target: the seeds once"
        # New inputs go to the first directory: not the seeds.
        corpus=$(mktemp -d) limit=-runs=0
    else
        echo "== $crate $target: $secs s"
        corpus=corpus/$target limit=-max_total_time=$secs
    fi
    (
        cd "crates/$crate"
        mkdir -p "$corpus"
        cargo +nightly fuzz run --fuzz-dir . --sanitizer none --target-dir "$target_dir" $profile \
            "$target" "$corpus" "seeds/$target" -- "$limit"
    ) 2>&1 | tee "$log" | grep --line-buffered -E '^#[0-9]+.*(pulse|DONE)|^(Done|==|SUMMARY|thread)|panicked' || true
    if ! grep -q '^Done ' "$log"; then
        echo "fuzz.sh: $crate $target failed: a build error, or a crash whose input is in crates/$crate/artifacts/$target/" >&2
        tail -n 40 "$log" >&2
        rm -f "$log"
        exit 1
    fi
    if [ "$secs" = 0 ]; then
        rm -rf "$corpus"
    fi
    runs_done=$(sed -n 's/^Done \([0-9]*\) runs in \([0-9]*\) second.*/\1 \2/p' "$log")
    cov=$(grep -E '^#[0-9]+.*DONE' "$log" | sed -n 's/.* cov: \([0-9]*\) .*/\1/p' | tail -n 1)
    set -- $runs_done
    if [ "$secs" = 0 ]; then
        summary+=("$(printf '%-16s %-14s %4s runs of the seeds  cov %s' "$crate" "$target" "$1" "${cov:-?}")")
    else
        summary+=("$(printf '%-16s %-14s %10s runs %5s s %8s exec/s  cov %s' "$crate" "$target" \
            "$1" "$2" "$(($1 / ($2 > 0 ? $2 : 1)))" "${cov:-?}")")
    fi
    rm -f "$log"
done

echo "== summary"
printf '%s\n' "${summary[@]}"
