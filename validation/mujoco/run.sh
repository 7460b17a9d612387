#!/usr/bin/env bash
# The validation table from a fresh clone, in one command: installs the
# pinned MuJoCo when it is missing, builds loopy (release), and runs
# run_table.py with the arguments given, e.g.
#   validation/mujoco/run.sh --jobs 2            # the full table into runs/validation (hours)
#   validation/mujoco/run.sh --ci --out /tmp/vt  # the 30 s pipeline check
set -euo pipefail
cd "$(dirname "$0")/../.."
if ! python3 -c 'import mujoco' >/dev/null 2>&1; then
    echo "== installing MuJoCo (validation/mujoco/requirements.txt)"
    python3 -m pip install --quiet --disable-pip-version-check -r validation/mujoco/requirements.txt
fi
cargo build --release --locked -q -p ring-emulator --bin loopy
exec python3 validation/mujoco/run_table.py --loopy target/release/loopy "$@"
