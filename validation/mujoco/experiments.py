#!/usr/bin/env python3
"""Reproduce FINDINGS.md: the matched comparisons and the one-at-a-time
experiments, on short cut schedules.

  python3 experiments.py --loopy target/release/loopy --out runs/mujoco-experiments [--only NAME ...]

Needs, besides the table's commands (run_table.LOOPY_CLI), the emulator's
replay of an arbitrary goal schedule:

  loopy replay --goals goals.csv --body body.json --out trace.csv

Schedules: `loopy run` makes the chemistry's goals from noise (seed 1,
preset calibrated); the settled pattern from t = 300 s is cut out, re-timed
to start at 0 and ramped from the circle over 10 s (G60: 60 s, metrics over
20-60 s; G160: 160 s, metrics over 30-160 s). Every engine replays the same
cut file. Writes experiments.csv and experiments.md. The MuJoCo contact runs
take 1-4 min each; the whole list about 1.5 h on one core.
"""
from __future__ import annotations

import argparse
import csv
import io
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import loopy_mujoco as lm  # noqa: E402
import run_table as rt  # noqa: E402

REPLAY_CLI = ["{loopy}", "replay", "--goals", "{goals}", "--body", "{body}", "--out", "{out}"]

# Goal sources: name -> (v, beta, failed, seconds of the source run, cut).
SOURCES = {
    "G60": (1.0, 225.0, 0, 360, (300, 360, 20)),
    "G60_v2": (2.0, 225.0, 0, 360, (300, 360, 20)),
    "G60_vm1": (-1.0, 225.0, 0, 360, (300, 360, 20)),
    "G60_b100": (1.0, 100.0, 0, 360, (300, 360, 20)),
    "G60_b300": (1.0, 300.0, 0, 360, (300, 360, 20)),
    "G160_f12": (1.0, 225.0, 12, 460, (300, 460, 30)),
    "G160_f18": (1.0, 225.0, 18, 460, (300, 460, 30)),
    "G160_f24": (1.0, 225.0, 24, 460, (300, 460, 30)),
}

TL, VTL, VS = ("coulomb", "torque-limited"), ("viscous", "torque-limited"), ("viscous", "stiff")
# MuJoCo experiments: name -> (source, (friction, servo), ModelOptions overrides).
MUJOCO = {
    "contacts": ("G60", TL, {}),
    "contacts-no-torque-limit": ("G60", ("coulomb", "stiff"), {}),
    "contacts-kp10": ("G60", TL, {"kp_scale": 10}),
    "contacts-mass0.1": ("G60", TL, {"mass_scale": 0.1}),
    "contacts-mass10": ("G60", TL, {"mass_scale": 10}),
    "contacts-at-joints": ("G60", TL, {"contacts": "capsule"}),
    "contacts-radius5mm": ("G60", TL, {"capsule_radius": 0.005}),
    "contacts-pyramidal": ("G60", TL, {"cone": "pyramidal"}),
    "contacts-noslip": ("G60", TL, {"noslip_iterations": 10}),
    "contacts-impratio10": ("G60", TL, {"impratio": 10}),
    "contacts-soft-weld": ("G60", TL, {"closure_solref": (0.02, 1.0), "closure_solimp": (0.9, 0.95, 0.001, 0.5, 2.0)}),
    "contacts-solref0.01": ("G60", TL, {"contact_solref": (0.01, 1.0)}),
    "contacts-solref0.005": ("G60", TL, {"contact_solref": (0.005, 1.0)}),
    "contacts-solref0.002": ("G60", TL, {"contact_solref": (0.002, 1.0)}),
    "contacts-solref0.001-dt0.5ms": ("G60", TL, {"contact_solref": (0.001, 1.0), "timestep": 5e-4}),
    "contacts-dt2ms": ("G60", TL, {"timestep": 2e-3}),
    "contacts-dt0.5ms": ("G60", TL, {"timestep": 5e-4}),
    "contacts-dt0.25ms": ("G60", TL, {"timestep": 2.5e-4}),
    "contacts-pitch0.5": ("G60", TL, {"pitch_stiffness": 0.5}),
    "contacts-pitch2": ("G60", TL, {"pitch_stiffness": 2.0}),
    "contacts-pitch20": ("G60", TL, {"pitch_stiffness": 20.0}),
    "contacts-pitch2-dt0.5ms": ("G60", TL, {"pitch_stiffness": 2.0, "timestep": 5e-4}),
    "contacts-pitch2-solref0.005": ("G60", TL, {"pitch_stiffness": 2.0, "contact_solref": (0.005, 1.0)}),
    "contacts-pitch2-mass10": ("G60", TL, {"pitch_stiffness": 2.0, "mass_scale": 10}),
    "contacts-pitch2-noslip": ("G60", TL, {"pitch_stiffness": 2.0, "noslip_iterations": 10}),
    "uniform": ("G60", TL, {"coulomb_model": "uniform"}),
    "uniform-dt2ms": ("G60", TL, {"coulomb_model": "uniform", "timestep": 2e-3}),
    "uniform-dt0.5ms": ("G60", TL, {"coulomb_model": "uniform", "timestep": 5e-4}),
    "uniform-mass0.1": ("G60", TL, {"coulomb_model": "uniform", "mass_scale": 0.1, "timestep": 1e-4}),
    "uniform-mass10": ("G60", TL, {"coulomb_model": "uniform", "mass_scale": 10}),
    "uniform-eps2mm-dt0.5ms": ("G60", TL, {"coulomb_model": "uniform", "coulomb_eps": 2e-3, "timestep": 5e-4}),
    "uniform-loadcv0.8": ("G60", TL, {"coulomb_model": "uniform", "load_cv": 0.8}),
    "uniform-loadcv0.8-seed2": ("G60", TL, {"coulomb_model": "uniform", "load_cv": 0.8, "load_seed": 2}),
    "uniform-loadcv0.8-redraw0.5s": ("G60", TL, {"coulomb_model": "uniform", "load_cv": 0.8, "load_redraw_s": 0.5}),
    "uniform-loadcv1.7": ("G60", TL, {"coulomb_model": "uniform", "load_cv": 1.7}),
    "viscous": ("G60", VTL, {}),
    "viscous-dt2ms": ("G60", VTL, {"timestep": 2e-3}),
    "viscous-dt0.5ms": ("G60", VTL, {"timestep": 5e-4}),
    "viscous-mass0.1": ("G60", VTL, {"mass_scale": 0.1}),
    "viscous-mass10": ("G60", VTL, {"mass_scale": 10}),
    "viscous-stiff-kp10": ("G60", VS, {"kp_scale": 10}),
    "viscous-stiff-kp100": ("G60", VS, {"kp_scale": 100, "timestep": 2.5e-4}),
}
for src in ("G60_v2", "G60_vm1", "G60_b100", "G60_b300", "G160_f12", "G160_f18", "G160_f24"):
    MUJOCO[f"{src}:contacts"] = (src, TL, {})
    MUJOCO[f"{src}:contacts-pitch2"] = (src, TL, {"pitch_stiffness": 2.0})
    MUJOCO[f"{src}:uniform"] = (src, TL, {"coulomb_model": "uniform"})
    MUJOCO[f"{src}:viscous"] = (src, VTL, {})
MUJOCO["G160_f18:uniform-eps0.1mm"] = ("G160_f18", TL, {"coulomb_model": "uniform", "coulomb_eps": 1e-4,
                                                        "timestep": 2.5e-5})

# Emulator body.json variants beyond the four models (extra BodyConfig fields).
EMULATOR_EXTRA = {"coulomb/torque-limited eps5mm": (TL, {"coulomb_eps_speed_m_s": 5e-3})}


def cut(src: str, dst: str, t0: float, t1: float, ramp: float = 10.0) -> None:
    """The schedule of `src` over (t0, t1], re-timed to start at 0, its goals
    blended from the circle (2 pi / N) over the first `ramp` seconds."""
    t, g, on = lm.read_goals(src)
    keep = (t > t0 + 1e-9) & (t <= t1 + 1e-9)
    t, g, on = t[keep] - t0, g[keep], on[keep]
    n = g.shape[1]
    s = np.clip(t / ramp, 0.0, 1.0)[:, None]
    g = 2 * np.pi / n + s * (g - 2 * np.pi / n)
    w = lm.AtomicWriter(dst)
    w.write("t," + ",".join(f"goal{i}" for i in range(n)) + "," + ",".join(f"on{i}" for i in range(n)) + "\n")
    for k in range(len(t)):
        w.write(f"{t[k]:.2f}," + ",".join(repr(float(x)) for x in g[k]) + ","
                + ",".join("1" if x else "0" for x in on[k]) + "\n")
    w.commit()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--loopy", required=True)
    ap.add_argument("--out", default="runs/mujoco-experiments")
    ap.add_argument("--only", nargs="*", help="MuJoCo experiment names (default: all)")
    ap.add_argument("--cli", help="JSON with loopy command templates to replace (run_table keys + replay)")
    a = ap.parse_args(argv)
    cli = dict(rt.LOOPY_CLI, replay=REPLAY_CLI)
    if a.cli:
        with open(a.cli) as f:
            cli.update(json.load(f))
    os.makedirs(a.out, exist_ok=True)
    log = os.path.join(a.out, "commands.log")
    names = a.only or list(MUJOCO)
    needed = sorted({MUJOCO[x][0] for x in names})
    rows = []

    def body_json(fr, sv, extra=None, tag=""):
        p = os.path.join(a.out, f"body-{fr}-{sv}{tag}.json")
        if not os.path.exists(p):
            base = os.path.join(a.out, f"body-{fr}-{sv}.json")
            if not os.path.exists(base):
                rt.sh(rt.fill(cli["export_body"], loopy=a.loopy, friction=fr, servo=sv, json=base), log)
            if extra:
                b = json.load(open(base))
                b.update(extra)
                lm.write_json_atomic(p, b)
        return p

    def analyze(trace, t0, t1, model):
        js = os.path.splitext(trace)[0] + ".analysis.json"
        rt.sh(rt.fill(cli["analyze"], loopy=a.loopy, trace=trace, json=js, model=model,
                      **{"from": f"{t0:g}", "to": f"{t1:g}"}), log)
        return rt.analysis_fields(js)

    for src in needed:
        v, beta, k, secs, (t0, t1, w0) = SOURCES[src]
        srcdir = os.path.join(a.out, f"source-{src}")
        if not os.path.exists(os.path.join(srcdir, "goals.csv")):
            rt.sh(rt.fill(cli["run"], loopy=a.loopy, preset=rt.PRESET, v=f"{v:g}", beta=f"{beta:g}",
                          fail=",".join(map(str, range(k))), seconds=secs, seed=1,
                          friction="viscous", servo="stiff", out=srcdir) + rt.GOALS_FLAG, log)
        goals = os.path.join(a.out, f"{src}.goals.csv")
        if not os.path.exists(goals):
            cut(os.path.join(srcdir, "goals.csv"), goals, t0, t1)
        models = [(f"{fr}/{sv}", body_json(fr, sv)) for fr, sv in rt.EMULATOR_MODELS]
        models += [(name, body_json(*m, extra=x, tag="-" + name.split()[-1])) for name, (m, x) in EMULATOR_EXTRA.items()]
        for name, bj in models:
            trace = os.path.join(a.out, f"{src}.emulator-{name.replace('/', '-').replace(' ', '-')}.trace.csv")
            if not os.path.exists(trace):
                rt.sh(rt.fill(cli["replay"], loopy=a.loopy, goals=goals, body=bj, out=trace), log)
            model = "emulator-" + name.replace("/", "-").replace(" ", "-")
            rows.append({"schedule": src, "engine": "emulator", "experiment": name,
                         **analyze(trace, w0, t1 - t0, model)})
    for name in names:
        src, (fr, sv), over = MUJOCO[name]
        _, _, _, _, (t0, t1, w0) = SOURCES[src]
        goals = os.path.join(a.out, f"{src}.goals.csv")
        trace = os.path.join(a.out, f"{src}.mujoco-{name.split(':')[-1]}.trace.csv")
        if not os.path.exists(trace):
            s = lm.replay(goals, lm.load_body(body_json(fr, sv)), lm.ModelOptions(**over), trace,
                          trace_dt=rt.TRACE_DT)
            lm.write_json_atomic(trace.replace(".trace.csv", ".replay.json"), s)
        rows.append({"schedule": src, "engine": "mujoco", "experiment": name.split(":")[-1],
                     **analyze(trace, w0, t1 - t0, "mujoco-" + name.split(":")[-1])})
        print(f"{name}: omega_ce {rows[-1]['omega_ce']:+.5f}", flush=True)
    cols = ["schedule", "engine", "experiment", "omega_ce", "omega_ce_std", "omega_me", "omega_mc", "lobes",
            "turning_distance"]
    buf = io.StringIO()
    wr = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
    wr.writeheader()
    wr.writerows(rows)
    w = lm.AtomicWriter(os.path.join(a.out, "experiments.csv"))
    w.write(buf.getvalue())
    w.commit()
    md = ["| schedule | engine | experiment | omega_ce | omega_me | omega_mc | lobes | turning distance |",
          "|---|---|---|---|---|---|---|---|"]
    md += [f"| {r['schedule']} | {r['engine']} | {r['experiment']} | {r['omega_ce']:+.5f} | {r['omega_me']:+.5f} | "
           f"{r['omega_mc']:+.5f} | {r['lobes']} | {r['turning_distance']:.3f} |" for r in rows]
    w = lm.AtomicWriter(os.path.join(a.out, "experiments.md"))
    w.write("\n".join(md) + "\n")
    w.commit()
    print("\n".join(md))


if __name__ == "__main__":
    main()
