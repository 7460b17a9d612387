"""Reproduces docs/reproduction.md, claim 5 "from noise": more lobes give
less cell rotation. The lobe-count presets, `loopy run --mode fast
--seconds 800`, seed 1: 6 lobes turn the cells at omega_ce = +0.0022, 4
lobes at +0.0070 and 3 lobes at +0.0086 rad/s.

    python lobe_count.py                 # the doc's runs, checked against its numbers
    python lobe_count.py --seconds 60    # quick, unchecked

Writes lobe_count.png when matplotlib is installed, and prints the table.
"""

import argparse

import loopy

PRESETS = ["calibrated-5-lobes", "calibrated-4-lobes", "calibrated-3-lobes"]
# The doc's figures at 800 s: (lobes, omega_ce to 4 decimals).
DOC = {"calibrated-5-lobes": (6, 0.0022), "calibrated-4-lobes": (4, 0.0070), "calibrated-3-lobes": (3, 0.0086)}
DOC_SECONDS = 800.0

# %% Run the three rings from noise.
p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
p.add_argument("--seconds", type=float, default=DOC_SECONDS)
p.add_argument("--out", default="lobe_count.png")
args = p.parse_args()
results = {name: loopy.run(preset=name, seconds=args.seconds, mode="fast", seed=1) for name in PRESETS}

# %% The table, and the doc's numbers when the runs are the doc's.
print(f"{'preset':22} {'lobes':>5} {'omega_mc':>9} {'omega_me':>9} {'omega_ce':>9}")
for name, r in results.items():
    s = r.summary
    print(f"{name:22} {s['lobes']:>5} {s['omega_mc']:+9.4f} {s['omega_me']:+9.4f} {s['omega_ce']:+9.4f}")
    if args.seconds == DOC_SECONDS:
        lobes, omega_ce = DOC[name]
        assert (s["lobes"], round(s["omega_ce"], 4)) == (lobes, omega_ce), (name, s["lobes"], s["omega_ce"])
if args.seconds == DOC_SECONDS:
    print("matches docs/reproduction.md")

# %% The figure: omega_ce against the lobe count, and one ring's shape.
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: no figure")
else:
    fig, (ax, shapes) = plt.subplots(1, 2, figsize=(9, 4))
    lobes = [r.summary["lobes"] for r in results.values()]
    ax.plot(lobes, [r.summary["omega_ce"] for r in results.values()], "o-")
    ax.set_xlabel("lobes")
    ax.set_ylabel("omega_ce (rad/s)")
    ax.set_title("cell rotation falls with the lobe count")
    for name, r in results.items():
        # The last trace row: the ring's shape at the end.
        shapes.plot(r.x[-1] - r.x[-1].mean(), r.y[-1] - r.y[-1].mean(), ".-", label=name)
    shapes.set_aspect("equal")
    shapes.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")
