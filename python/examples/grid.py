"""The sweep the examples share: a grid over beta and v, one `loopy.run`
per point, and the table of results (one row per run, CSV)."""

import argparse
import csv
import itertools
from typing import Dict, Iterable, List

import loopy

# The summary figures each row keeps.
FIGURES = ["lobes", "omega_mc", "omega_me", "omega_ce", "turning_distance"]


def arguments(description: str) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--beta", type=float, nargs="+", default=[200.0, 250.0, 300.0])
    p.add_argument("--v", type=float, nargs="+", default=[0.5, 1.0, 2.0])
    p.add_argument("--cells", type=int, default=36)
    p.add_argument("--seconds", type=float, default=600.0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default="results.csv", help="the table to write")
    return p.parse_args()


def points(args: argparse.Namespace) -> List[Dict[str, float]]:
    """Every (beta, v) of the grid, beta slowest."""
    return [{"beta": b, "v": v} for b, v in itertools.product(args.beta, args.v)]


def run_point(point: Dict[str, float], cells: int, seconds: float) -> Dict[str, object]:
    """One fast-mode run at `point`: its parameters and summary figures."""
    summary = loopy.run(cells=cells, seconds=seconds, params=point).summary
    return {**point, **{k: summary[k] for k in FIGURES}}


def write(rows: Iterable[Dict[str, object]], path: str) -> None:
    rows = list(rows)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {path}: {len(rows)} runs")
