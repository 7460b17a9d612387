#!/usr/bin/env bash
# Every check CI runs, in order. Installs what it needs when missing.
set -euo pipefail
cd "$(dirname "$0")/.."

# Each section prints the seconds the one before it took, and the end the total.
started=$(date +%s)
section_started=$started
section() {
    local now
    now=$(date +%s)
    [ "$section_started" = "$started" ] || echo "   ($((now - section_started)) s)"
    section_started=$now
    echo "== $*"
}
trap 'echo "   ($(($(date +%s) - section_started)) s; $(($(date +%s) - started)) s in all)"; df -h . | tail -n 1' EXIT

# Every build here starts clean, so incremental state would only take disk
# (about 1.6 GB over the workspaces); a full disk kills the linker.
export CARGO_INCREMENTAL=0

need_apt=()
command -v qemu-system-arm >/dev/null 2>&1 || need_apt+=(qemu-system-arm)
pkg-config --exists libudev 2>/dev/null || need_apt+=(libudev-dev pkg-config)
if [ ${#need_apt[@]} -gt 0 ]; then
    echo "== installing: ${need_apt[*]}"
    if [ "$(id -u)" = 0 ]; then sudo=""; else sudo="sudo"; fi
    $sudo apt-get update -qq
    $sudo apt-get install -y -qq "${need_apt[@]}"
fi
for t in thumbv6m-none-eabi thumbv7m-none-eabi thumbv7em-none-eabihf; do
    if ! rustup target list --installed | grep -qx "$t"; then
        echo "== installing the $t target"
        rustup target add "$t"
    fi
done
# The official ROBOTIS SDK, for the interop test (ring-emulator/tests/interop.rs).
if ! python3 -c 'import dynamixel_sdk' >/dev/null 2>&1; then
    echo "== installing the Dynamixel SDK (validation/dynamixel-sdk/requirements.txt)"
    python3 -m pip install --quiet --disable-pip-version-check \
        -r validation/dynamixel-sdk/requirements.txt
fi
# MuJoCo and pytest, for the validation's short check (validation/mujoco);
# pyarrow and pandas, for the Parquet trace's check (tests/trace_formats.rs).
if ! python3 -c 'import mujoco, pytest, pyarrow, pandas' >/dev/null 2>&1; then
    echo "== installing MuJoCo (validation/mujoco/requirements.txt)"
    python3 -m pip install --quiet --disable-pip-version-check \
        -r validation/mujoco/requirements.txt
fi
rustup component list --installed | grep -q '^rustfmt' || rustup component add rustfmt
rustup component list --installed | grep -q '^clippy' || rustup component add clippy

section "cargo fmt --check"
cargo fmt --all --check

section "cargo clippy"
cargo clippy --workspace --all-targets --locked -- -D warnings

section "no_std crates for thumbv6m, thumbv7m, thumbv7em (no default features)"
for t in thumbv6m-none-eabi thumbv7m-none-eabi thumbv7em-none-eabihf; do
    cargo build --locked --target "$t" --no-default-features -p cell-firmware -p hal-dynamixel
done

section "tests"
if cargo nextest --version >/dev/null 2>&1; then
    cargo nextest run --workspace --locked --no-fail-fast
else
    cargo test --workspace --locked --no-fail-fast --lib --bins --tests
fi
section "doc tests"
cargo test --workspace --locked --doc

# The full table is its own command (hours): docs/validation.md.
section "validation/mujoco: pytest, and the pipeline on 30 s of robot time (run_table.py --ci)"
python3 -m pytest -q -p no:cacheprovider validation/mujoco
# The tests built it; with the workspace's features this is a no-op
# (`-p ring-emulator` alone would resolve others and rebuild Arrow).
cargo build --workspace --locked -q --bins
vt=$(mktemp -d)
python3 validation/mujoco/run_table.py --loopy target/debug/loopy --ci --out "$vt"
rm -rf "$vt"
section "validation/mujoco: the wall case against MuJoCo, short (run_wall.py --ci)"
vw=$(mktemp -d)
python3 validation/mujoco/run_wall.py --loopy target/debug/loopy --ci --out "$vw"
rm -rf "$vw"

section "a sweep through a real one-node Slurm (scripts/slurm-test.sh)"
if [ "$(id -u)" = 0 ]; then
    scripts/slurm-test.sh target/debug/loopy
else
    sudo scripts/slurm-test.sh "$PWD/target/debug/loopy"
fi

# ---- the Python module (python/, a member of the workspace) ----
# fmt and clippy above covered it. Built in the dev profile, it resolves the
# workspace's features and so reuses the test build's dependencies; `pip
# install ./python` alone builds a release wheel.
if ! python3 -c 'import maturin, numpy, pytest, dask.distributed' >/dev/null 2>&1; then
    echo "== installing maturin, numpy, pytest, dask[distributed]"
    python3 -m pip install --quiet --disable-pip-version-check \
        "maturin>=1.5,<2" numpy pytest "dask[distributed]"
fi
section "python/: pip install ./python (dev profile), pytest, the examples on a small grid"
MATURIN_PEP517_ARGS="--profile dev" python3 -m pip install --quiet --disable-pip-version-check \
    --no-build-isolation --force-reinstall --no-deps ./python
python3 -m pytest -q -p no:cacheprovider python/tests
root=$PWD
ex=$(mktemp -d)
grid=(--beta 200 300 --v 0.5 1 2 --cells 12 --seconds 10)
(cd "$ex" && python3 "$root/python/examples/sweep_threads.py" "${grid[@]}" --out threads.csv)
(cd "$ex" && python3 "$root/python/examples/sweep_dask.py" "${grid[@]}" --out dask.csv)
cmp "$ex/threads.csv" "$ex/dask.csv"
(cd "$ex" && python3 "$root/python/examples/lobe_count.py" --seconds 30)
rm -rf "$ex"

# ---- board images (crates/*, each its own workspace) ----
host=$(rustc -vV | sed -n 's/^host: //p')
section "crates/cell-board: fmt, clippy, host tests"
(
    cd crates/cell-board
    cargo fmt --check
    cargo clippy --locked --all-targets --features bench -- -D warnings
    cargo clippy --locked --features bench --target thumbv7em-none-eabihf -- -D warnings
    cargo clippy --locked --features bench --target thumbv6m-none-eabi -- -D warnings
    cargo test --locked
    cargo build --locked -q --examples
)
# size ELF FLASH_KIB RAM_KIB: the budget check, plus a check that the main
# loop is in the image (its boot line; an image LLVM cut short after a
# panic it could prove would pass the size check alone).
size() {
    crates/cell-board/target/debug/examples/size "$@"
    if ! grep -aq "torque enable" "$1"; then
        echo "size: $1 does not contain the main loop" >&2
        return 1
    fi
}

section "crates/cell-m4f: fmt, clippy, release image, size budget, QEMU smoke"
(
    cd crates/cell-m4f
    cargo fmt --check
    cargo clippy --locked --release -- -D warnings
    cargo clippy --locked --release --features bench -- -D warnings
    cargo clippy --locked --examples --lib --target "$host" -- -D warnings
    cargo build --locked --release
)
size crates/cell-m4f/target/thumbv7em-none-eabihf/release/cell-m4f 48 8
(cd crates/cell-m4f && cargo run --locked -q --example smoke --target "$host" -- target/thumbv7em-none-eabihf/release/cell-m4f)

section "crates/cell-stm32f4: fmt, clippy, F405, F411 and QEMU images, size budgets, netduinoplus2 smoke"
(
    cd crates/cell-stm32f4
    cargo fmt --check
    cargo clippy --locked --release --features qemu -- -D warnings
    cargo clippy --locked --release --features qemu,bench -- -D warnings
    cargo clippy --locked --release -- -D warnings
    cargo clippy --locked --release --no-default-features --features stm32f411 -- -D warnings
    cargo clippy --locked --examples --lib --target "$host" -- -D warnings
    mkdir -p target/images
    cargo build --locked --release --no-default-features --features stm32f411
    cp target/thumbv7em-none-eabihf/release/cell-stm32f4 target/images/cell-stm32f4-f411
    cargo build --locked --release
    cp target/thumbv7em-none-eabihf/release/cell-stm32f4 target/images/cell-stm32f4-f405
    cargo build --locked --release --features qemu
)
size crates/cell-stm32f4/target/images/cell-stm32f4-f411 48 16
size crates/cell-stm32f4/target/images/cell-stm32f4-f405 48 16
size crates/cell-stm32f4/target/thumbv7em-none-eabihf/release/cell-stm32f4 48 16
(cd crates/cell-stm32f4 && cargo run --locked -q --example smoke --target "$host" -- target/thumbv7em-none-eabihf/release/cell-stm32f4)

section "crates/cell-openrb150: fmt, clippy, release image (SAMD21, Cortex-M0+), size budget"
(
    cd crates/cell-openrb150
    cargo fmt --check
    cargo clippy --locked --release -- -D warnings
    cargo clippy --locked --lib --target "$host" -- -D warnings
    cargo build --locked --release
)
size crates/cell-openrb150/target/thumbv6m-none-eabi/release/cell-openrb150 64 16

section "crates/cell-m0: fmt, clippy, Cortex-M0 image, bit-identity with the host in QEMU microbit"
(
    cd crates/cell-m0
    cargo fmt --check
    cargo clippy --locked --release -- -D warnings
    cargo clippy --locked --examples --lib --target "$host" -- -D warnings
    cargo test --locked --lib --target "$host"
    cargo build --locked --release
    crates_board=../cell-board/target/debug/examples/size
    "$crates_board" target/thumbv6m-none-eabi/release/cell-m0 64 16
    cargo run --locked -q --example check --target "$host" -- target/thumbv6m-none-eabi/release/cell-m0
)

# ---- fuzz crates (crates/fuzz-*, each its own workspace) ----
# On stable: fmt, clippy of the targets and seed generators, and the
# committed seeds compared with their generators, which run each seed
# through its target's checks (libFuzzer's C++ is not built for these).
# With nightly: every target built with cargo-fuzz (installed when
# missing, about 40 s) and its seeds run once; FUZZ_SECONDS=N fuzzes each
# target N s instead. The long run is scripts/fuzz.sh.
section "crates/fuzz-seeds (their seed writer): fmt, clippy"
(cd crates/fuzz-seeds && cargo fmt --check && cargo clippy --locked --all-targets -- -D warnings)
for c in fuzz-cell fuzz-dynamixel fuzz-recording; do
    section "crates/$c: fmt, clippy, seeds"
    (
        cd "crates/$c"
        cargo fmt --check
        cargo clippy --locked --all-targets --no-default-features -- -D warnings
        cargo run --locked -q --no-default-features --example seeds -- --check
    )
done
if cargo +nightly --version >/dev/null 2>&1; then
    section "the fuzz targets built with cargo-fuzz (scripts/fuzz.sh)"
    scripts/fuzz.sh "${FUZZ_SECONDS:-0}"
else
    echo "== no nightly toolchain: the fuzz targets are checked on stable, not built with cargo-fuzz"
fi
