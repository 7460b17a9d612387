#!/usr/bin/env python3
"""The validation table: the emulator's body models beside MuJoCo.

For each condition (v, beta, failed motors) it
  1. runs `loopy run` once per emulator body model (viscous/coulomb x
     stiff/torque-limited), which writes goals.csv and trace.csv;
  2. writes body.json per model with `loopy export body`;
  3. replays the goals through MuJoCo (loopy_mujoco.py) for each MuJoCo
     variant, writing trace.csv;
  4. computes every metric with `loopy analyze` on every trace (one
     definition for both engines: ring-emulator/src/measure/, the Recorder
     that `loopy run` measures with), each summary naming its model;
  5. writes table.csv, table.json and table.md into --out (atomically).

  python3 run_table.py --loopy target/release/loopy --out runs/validation
  python3 run_table.py --loopy target/release/loopy --ci --out /tmp/vt-ci

The `loopy` command lines are the templates in LOOPY_CLI below; if the Rust
side names an option differently, pass --cli FILE.json with the templates
to replace (same keys). Placeholders: {loopy} {preset} {v} {beta} {fail}
{seconds} {seed} {friction} {servo} {out} {trace} {from} {to} {json} {model}.
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import csv
import io
import json
import math
import os
import shlex
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import loopy_mujoco as lm  # noqa: E402

# The contract's commands (see README.md, "Contract"). `run` writes
# {out}/trace.csv, and with GOALS_FLAG appended {out}/goals.csv;
# `export_body` writes body.json to {json}; `analyze` writes its window and
# summary JSON to {json}.
LOOPY_CLI = {
    "run": ["{loopy}", "run", "--mode", "fast", "--preset", "{preset}",
            "--param", "v={v}", "--param", "beta={beta}", "--fail", "{fail}",
            "--seconds", "{seconds}", "--seed", "{seed}",
            "--friction", "{friction}", "--servo", "{servo}", "--out", "{out}"],
    "export_body": ["{loopy}", "export", "body", "--friction", "{friction}",
                    "--servo", "{servo}", "--out", "{json}"],
    "analyze": ["{loopy}", "analyze", "{trace}", "--from", "{from}", "--to", "{to}",
                "--model", "{model}", "--json", "{json}"],
}
# Appended to the first emulator run of a condition: the chemistry does not
# depend on the body (fast mode), so one goals.csv serves every engine.
GOALS_FLAG = ["--goals"]
# Trace rows every 20 ms, as `loopy run` samples its metrics, so that both
# engines are measured at the same instants.
TRACE_DT = 0.02

EMULATOR_MODELS = [("viscous", "stiff"), ("viscous", "torque-limited"),
                   ("coulomb", "stiff"), ("coulomb", "torque-limited")]

# MuJoCo variants: name -> (friction, servo, ModelOptions overrides).
MUJOCO_VARIANTS = {
    # The full rigid-body model: capsule links, contact spheres, gravity,
    # Coulomb contacts solved by MuJoCo.
    "mujoco-contacts": ("coulomb", "torque-limited", {}),
    # The same with out-of-plane compliance at every joint (2 N m/rad), so
    # that each cell rests on the floor with about its own weight.
    "mujoco-contacts-compliant": ("coulomb", "torque-limited", {"pitch_stiffness": 2.0}),
    # The matched settings: MuJoCo's dynamics (inertia, servo compliance,
    # weld closure) with the emulator's floor laws at the same points.
    "mujoco-uniform-coulomb": ("coulomb", "torque-limited", {"coulomb_model": "uniform"}),
    "mujoco-viscous": ("viscous", "torque-limited", {}),
}

PRESET = "calibrated"


def conditions(ci: bool) -> list[dict]:
    """The table's rows: three sweeps through (v, beta, failed) that share
    the base point v = 1, beta = 225, 0 failed."""
    if ci:
        return [{"v": 1.0, "beta": 225.0, "failed": 6, "sweep": "ci"}]
    rows = []
    seen = set()
    for v in (-1.0, 1.0, 2.0):
        rows.append({"v": v, "beta": 225.0, "failed": 0, "sweep": "wave-speed"})
    for beta in (100.0, 225.0, 300.0):
        rows.append({"v": 1.0, "beta": beta, "failed": 0, "sweep": "lobe-size"})
    for k in (0, 6, 12, 18, 24):
        rows.append({"v": 1.0, "beta": 225.0, "failed": k, "sweep": "failure"})
    out = []
    for r in rows:
        key = (r["v"], r["beta"], r["failed"])
        r["also_in"] = [x["sweep"] for x in rows if (x["v"], x["beta"], x["failed"]) == key]
        if key not in seen:
            seen.add(key)
            out.append(r)
    return out


def cond_name(c: dict) -> str:
    return f"v{c['v']:+g}_beta{c['beta']:g}_failed{c['failed']}"


def fill(template: list[str], **kw) -> list[str]:
    return [t.format(**kw) for t in template]


def sh(cmd: list[str], log: str) -> None:
    with open(log, "a") as f:
        f.write("$ " + " ".join(shlex.quote(c) for c in cmd) + "\n")
        f.flush()
        r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
    if r.returncode != 0:
        raise RuntimeError(f"command failed ({r.returncode}), see {log}: {' '.join(cmd)}")


def analysis_fields(path: str) -> dict:
    """The metrics of a `loopy analyze` JSON. Accepts the fields at the top
    level, under "summary", or under "window"."""
    with open(path) as f:
        d = json.load(f)
    if isinstance(d, list):
        d = d[0]
    for key in ("window", "summary"):
        if isinstance(d.get(key), dict):
            d = {**d, **d[key]}
    want = ["omega_ce", "omega_ce_std", "omega_me", "omega_mc", "lobes", "turning_distance",
            "speed_valleys_m_s", "speed_tips_m_s"]
    out = {}
    for k in want:
        v = d.get(k)
        out[k] = float("nan") if v is None else v
    return out


def run_condition(c: dict, a, cli: dict) -> list[dict]:
    name = cond_name(c)
    base = os.path.join(a.out, name)
    os.makedirs(base, exist_ok=True)
    log = os.path.join(base, "commands.log")
    fail = ",".join(str(i) for i in range(c["failed"]))
    rows = []
    t_from, t_to = a.seconds * a.window_from, a.seconds
    # 1. Emulator runs (cheap), one per body model.
    goals = None
    for fr, sv in EMULATOR_MODELS:
        out = os.path.join(base, f"emulator-{fr}-{sv}")
        first = goals is None
        done = os.path.exists(os.path.join(out, "trace.csv")) and (
            not first or os.path.exists(os.path.join(out, "goals.csv")))
        if not (a.resume and done):
            sh(fill(cli["run"], loopy=a.loopy, preset=a.preset, v=f"{c['v']:g}", beta=f"{c['beta']:g}",
                    fail=fail, seconds=f"{a.seconds:g}", seed=a.seed, friction=fr, servo=sv, out=out)
               + (GOALS_FLAG if first else []), log)
        goals = goals or os.path.join(out, "goals.csv")
        rows.append({"engine": "emulator", "model": f"{fr}/{sv}", "trace": os.path.join(out, "trace.csv"),
                     "model_name": f"emulator-{fr}-{sv}"})
    # 2-3. MuJoCo replays of the same goals.
    for var in a.mujoco:
        fr, sv, over = MUJOCO_VARIANTS[var]
        bj = os.path.join(base, f"body-{fr}-{sv}.json")
        if not os.path.exists(bj):
            sh(fill(cli["export_body"], loopy=a.loopy, friction=fr, servo=sv, json=bj), log)
        body = lm.load_body(bj)
        if a.mass is not None:
            body["mass_per_cell_kg"] = a.mass
        opt = lm.ModelOptions(**over)
        if a.timestep:
            opt.timestep = a.timestep
        out = os.path.join(base, var)
        os.makedirs(out, exist_ok=True)
        trace = os.path.join(out, "trace.csv")
        if not (a.resume and os.path.exists(trace)):
            s = lm.replay(goals, body, opt, trace, trace_dt=TRACE_DT)
            lm.write_json_atomic(os.path.join(out, "replay.json"), s)
        rows.append({"engine": "mujoco", "model": var, "trace": trace, "model_name": var})
    # 4. One analysis for all traces.
    for r in rows:
        js = os.path.join(os.path.dirname(r["trace"]), "analysis.json")
        sh(fill(cli["analyze"], loopy=a.loopy, trace=r["trace"], json=js, model=r.pop("model_name"),
                **{"from": f"{t_from:g}", "to": f"{t_to:g}"}), log)
        r.update(analysis_fields(js))
        r.update({"condition": name, "v": c["v"], "beta": c["beta"], "failed": c["failed"],
                  "sweeps": "+".join(c["also_in"]) if "also_in" in c else c["sweep"]})
        rp = os.path.join(os.path.dirname(r["trace"]), "replay.json")
        if os.path.exists(rp):
            with open(rp) as f:
                s = json.load(f)
            r["wall_s"] = s["wall_s"]
            r["closure_angle_max_rad"] = s["closure_angle_max_rad"]
            r["cell_load_cv"] = s.get("cell_load_cv")
    return rows


def write_outputs(rows: list[dict], a) -> None:
    cols = ["condition", "sweeps", "v", "beta", "failed", "engine", "model", "omega_ce", "omega_ce_std",
            "omega_me", "omega_mc", "lobes", "turning_distance", "speed_valleys_m_s", "speed_tips_m_s",
            "cell_load_cv", "trace"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow(r)
    wr = lm.AtomicWriter(os.path.join(a.out, "table.csv"))
    wr.write(buf.getvalue())
    wr.commit()
    lm.write_json_atomic(os.path.join(a.out, "table.json"), {
        "preset": a.preset, "seconds": a.seconds, "window": [a.seconds * a.window_from, a.seconds],
        "seed": a.seed, "mujoco": lm.mujoco.__version__ if lm.mujoco else None,
        "note": "omega in rad/s of robot time, CCW positive; failed = cells 0..k-1 limp from t = 0",
        "rows": rows})
    f = lambda x: "nan" if isinstance(x, float) and math.isnan(x) else (f"{x:+.4f}" if isinstance(x, float) else str(x))
    lines = [f"Preset `{a.preset}`, {a.seconds:g} s per run, metrics over "
             f"[{a.seconds * a.window_from:g}, {a.seconds:g}] s (`loopy analyze`).", "",
             "| v | beta | failed | engine | model | omega_ce | omega_me | omega_mc | lobes | turning distance |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['v']:g} | {r['beta']:g} | {r['failed']} | {r['engine']} | {r['model']} | "
                     f"{f(r['omega_ce'])} | {f(r['omega_me'])} | {f(r['omega_mc'])} | {r['lobes']} | "
                     f"{f(r['turning_distance'])} |")
    wr = lm.AtomicWriter(os.path.join(a.out, "table.md"))
    wr.write("\n".join(lines) + "\n")
    wr.commit()
    wr = lm.AtomicWriter(os.path.join(a.out, "table-wide.md"))
    wr.write(wide_tables(rows, a))
    wr.commit()


def wide_tables(rows: list[dict], a) -> str:
    """One table per metric: a row per condition, a column per model (the
    layout of docs/validation.md), and each MuJoCo model's omega_ce against
    the emulator model it is matched with."""
    models = []
    for r in rows:
        if r["model"] not in models:
            models.append(r["model"])
    conds = []
    for r in rows:
        if r["condition"] not in conds:
            conds.append(r["condition"])
    at = {(r["condition"], r["model"]): r for r in rows}

    def num(x, fmt):
        return "nan" if not isinstance(x, (int, float)) or math.isnan(x) else format(x, fmt)

    out = [f"Preset `{a.preset}`, seed {a.seed}, {a.seconds:g} s per run, metrics over "
           f"[{a.seconds * a.window_from:g}, {a.seconds:g}] s by `loopy analyze` on each trace.", ""]
    head = "| v | beta | failed | " + " | ".join(models) + " |"
    rule = "|---|---|---|" + "---|" * len(models)
    for key, fmt, title in (("omega_ce", "+.5f", "omega_ce (rad/s)"), ("omega_me", "+.4f", "omega_me (rad/s)"),
                            ("omega_mc", "+.4f", "omega_mc (rad/s)"), ("lobes", "d", "lobes"),
                            ("turning_distance", ".3f", "turning distance"),
                            ("speed_valleys_m_s", ".4f", "mean |tangential speed| in the valleys (m/s)"),
                            ("speed_tips_m_s", ".4f", "mean |tangential speed| at the lobe tips (m/s)")):
        out += [f"**{title}**", "", head, rule]
        for c in conds:
            r0 = next(r for r in rows if r["condition"] == c)
            cells = [num(at[(c, m)][key], fmt) if (c, m) in at else "" for m in models]
            out.append(f"| {r0['v']:g} | {r0['beta']:g} | {r0['failed']} | " + " | ".join(cells) + " |")
        out.append("")
    pairs = [(m, MATCHED.get(m)) for m in models if m in MATCHED]
    if pairs:
        out += ["**MuJoCo omega_ce against the emulator model it is matched with** "
                "(MuJoCo / emulator - 1)", "",
                "| v | beta | failed | " + " | ".join(f"{m} / {e}" for m, e in pairs) + " |",
                "|---|---|---|" + "---|" * len(pairs)]
        for c in conds:
            r0 = next(r for r in rows if r["condition"] == c)
            cells = []
            for m, e in pairs:
                x, y = at.get((c, m)), at.get((c, e))
                if x and y and abs(y["omega_ce"]) > 0:
                    cells.append(f"{100 * (x['omega_ce'] / y['omega_ce'] - 1):+.0f} %")
                else:
                    cells.append("")
            out.append(f"| {r0['v']:g} | {r0['beta']:g} | {r0['failed']} | " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)


# Each MuJoCo variant and the emulator model whose floor and servo it has.
MATCHED = {
    "mujoco-contacts": "coulomb/torque-limited",
    "mujoco-contacts-compliant": "coulomb/torque-limited",
    "mujoco-uniform-coulomb": "coulomb/torque-limited",
    "mujoco-viscous": "viscous/torque-limited",
}


def ci_checks(rows: list[dict]) -> list[str]:
    """What the CI mode asserts: every trace exists and parses, every metric
    is finite, and the viscous MuJoCo trace stays within 5 mm of the
    emulator's torque-limited viscous one (the models agree there)."""
    errs = []
    for r in rows:
        for k in ("omega_ce", "omega_me", "omega_mc", "turning_distance", "speed_valleys_m_s", "speed_tips_m_s"):
            if not (isinstance(r[k], (int, float)) and math.isfinite(r[k])):
                errs.append(f"{r['model']}: {k} = {r[k]!r}")
    # Only viscous: under Coulomb friction the shape of a limp segment is
    # path dependent (FINDINGS.md: two emulator runs that differ only in the
    # regularisation speed are 8 cm apart after 30 s), so only window means
    # compare there.
    for emu_model, mj_model in (("viscous/torque-limited", "mujoco-viscous"),):
        emu = next((r for r in rows if r["model"] == emu_model), None)
        mj = next((r for r in rows if r["model"] == mj_model), None)
        if emu and mj:
            d = trace_distance(emu["trace"], mj["trace"])
            print(f"{emu_model} against {mj_model}: cells at most {d * 1e3:.2f} mm apart")
            if not d < 5e-3:
                errs.append(f"{emu_model} and {mj_model} traces differ by {d * 1e3:.1f} mm (> 5 mm)")
    return errs


def trace_distance(a: str, b: str) -> float:
    """Largest distance between the same cell at the same time in two
    traces (rows matched by t)."""
    import numpy as np

    def load(p):
        x = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
        return {round(r[0], 4): r[1:].reshape(-1, 3)[:, :2] for r in x}

    A, B = load(a), load(b)
    common = sorted(set(A) & set(B))
    if not common:
        return float("inf")
    return max(float(np.max(np.linalg.norm(A[t] - B[t], axis=1))) for t in common)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--loopy", required=True, help="path of a loopy binary implementing the contract")
    ap.add_argument("--out", default="runs/validation")
    ap.add_argument("--ci", action="store_true",
                    help="one condition (v=1, beta=225, 6 failed), 30 s of robot time, 2 ms MuJoCo step: "
                         "checks the pipeline end to end in under a minute")
    ap.add_argument("--seconds", type=float, help="robot seconds per run (default 600; --ci: 30)")
    ap.add_argument("--window-from", type=float, default=0.5, help="metrics from this fraction of the run")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--preset", default=PRESET,
                    help=f"loopy preset of every run (default {PRESET}; e.g. calibrated-5-lobes for claim 5)")
    ap.add_argument("--jobs", type=int, default=1, help="conditions run in parallel (2 cores: at most 2)")
    ap.add_argument("--mujoco", nargs="*", default=None, choices=sorted(MUJOCO_VARIANTS),
                    help="MuJoCo variants (default: all; --ci: mujoco-contacts and mujoco-viscous)")
    ap.add_argument("--timestep", type=float, help="MuJoCo step (default: ModelOptions, 1 ms; --ci: 2 ms)")
    ap.add_argument("--mass", type=float, help="override mass_per_cell_kg of the exported body.json")
    ap.add_argument("--cli", help="JSON file with loopy command templates to replace (keys of LOOPY_CLI)")
    ap.add_argument("--resume", action="store_true", help="keep traces that already exist")
    ap.add_argument("--conditions", nargs="*", metavar="NAME",
                    help="only these conditions, by folder name (e.g. v+1_beta225_failed0)")
    a = ap.parse_args(argv)
    if lm.mujoco is None:
        raise SystemExit("the mujoco package is missing: pip install -r validation/mujoco/requirements.txt")
    if a.seconds is None:
        a.seconds = 30.0 if a.ci else 600.0
    if a.mujoco is None:
        a.mujoco = (["mujoco-contacts", "mujoco-uniform-coulomb", "mujoco-viscous"] if a.ci
                    else list(MUJOCO_VARIANTS))
    if a.ci and a.timestep is None:
        a.timestep = 0.002
    cli = dict(LOOPY_CLI)
    if a.cli:
        with open(a.cli) as f:
            cli.update(json.load(f))
    os.makedirs(a.out, exist_ok=True)
    started = time.time()
    conds = conditions(a.ci)
    if a.conditions:
        unknown = set(a.conditions) - {cond_name(c) for c in conds}
        if unknown:
            raise SystemExit(f"unknown conditions {sorted(unknown)}; "
                             f"choose from {[cond_name(c) for c in conds]}")
        conds = [c for c in conds if cond_name(c) in a.conditions]
    rows = []
    with cf.ProcessPoolExecutor(max_workers=max(1, a.jobs)) as ex:
        for res in ex.map(run_condition, conds, [a] * len(conds), [cli] * len(conds)):
            rows.extend(res)
    write_outputs(rows, a)
    print(open(os.path.join(a.out, "table.md")).read())
    print(f"{len(conds)} conditions, {len(rows)} traces in {time.time() - started:.0f} s; wrote {a.out}/table.*")
    if a.ci:
        errs = ci_checks(rows)
        for e in errs:
            print("FAIL:", e)
        n = len(rows) * 4 + 1
        print(f"{n - len(errs)} passed, {len(errs)} failed")
        if errs:
            sys.exit(1)


if __name__ == "__main__":
    main()
