"""Benchmark (not a test): loopy.run against the loopy CLI for the same run,
and the cost of handing back the arrays of a 600 s, 36-cell run.

    cargo build --release -p ring-emulator --bin loopy
    pip install ./python
    python python/bench.py [--seconds 600] [--repeat 3] [--cli target/release/loopy]

Targets (issue 24): loopy.run costs at most 5 % more than the CLI, and the
arrays come back in under a second. Each figure is the best of --repeat.
"""

import argparse
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import loopy

REPO = Path(__file__).resolve().parents[1]


def best(repeat, f):
    """The shortest wall time of `repeat` calls of f, and f's last result."""
    times, result = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        result = f()
        times.append(time.perf_counter() - t)
    return min(times), result


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seconds", type=float, default=600.0)
    p.add_argument("--cells", type=int, default=36)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--cli", type=Path, default=REPO / "target" / "release" / "loopy")
    a = p.parse_args()
    if not a.cli.is_file():
        raise SystemExit(f"{a.cli} is missing: cargo build --release -p ring-emulator --bin loopy")
    flags = ["--cells", str(a.cells), "--seconds", str(a.seconds), "--mode", "fast"]
    tmp = Path(tempfile.mkdtemp())
    try:
        def cli():
            out = tmp / "cli"
            subprocess.run([str(a.cli), "run", *flags, "--out", str(out)], check=True, capture_output=True)

        def py_files():
            return loopy.run(cells=a.cells, seconds=a.seconds, out=tmp / "py")

        def py_arrays():
            return loopy.run(cells=a.cells, seconds=a.seconds)

        t_cli, _ = best(a.repeat, cli)
        t_files, _ = best(a.repeat, py_files)
        t_arrays, r = best(a.repeat, py_arrays)
    finally:
        shutil.rmtree(tmp)
    # The simulation loop's own time, from the summary's real-time factor.
    loop = a.seconds / r.summary["real_time_factor"]
    rows, cells = r.x.shape
    mb = sum(x.nbytes for x in (r.t, r.x, r.y, r.theta)) / 1e6
    print(f"{a.cells} cells, {a.seconds:g} s, fast mode, best of {a.repeat}")
    print(f"CLI `loopy run --out`            {t_cli:8.3f} s")
    print(f"loopy.run(out=...)  same files   {t_files:8.3f} s  ({100 * (t_files / t_cli - 1):+.1f} % vs CLI)")
    print(f"loopy.run()         arrays only  {t_arrays:8.3f} s  ({100 * (t_arrays / t_cli - 1):+.1f} % vs CLI)")
    print(f"  of which the ring's loop       {loop:8.3f} s")
    print(f"  outside the loop (parse, summary, {rows} x {cells} arrays, {mb:.1f} MB)  {t_arrays - loop:8.4f} s")
    t0 = time.perf_counter()
    total = float(r.x.sum() + r.y.sum() + r.theta.sum() + r.t.sum())
    print(f"reading every element of the arrays in numpy  {time.perf_counter() - t0:8.4f} s  (sum {total:.3g})")


if __name__ == "__main__":
    main()
