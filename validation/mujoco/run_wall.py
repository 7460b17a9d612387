#!/usr/bin/env python3
"""The wall case in both engines: the emulator's contacts against MuJoCo's.

  1. `loopy run --mode fast --world wall.toml --goals`: the 36-cell ring
     beside a fixed box (issue 23's wall: x from 0.6 to 0.8, y from -0.5 to
     0.5), viscous floor, stiff servos (which a world runs through the
     compliant model without a torque limit);
  2. `loopy export body` with the same floor and servo;
  3. the goals replayed through MuJoCo (loopy_mujoco.py, the matched
     `mujoco-viscous` model: the emulator's floor law at its sample points)
     with the box as a fixed MuJoCo geom (wall.py), contact forces by
     mj_contactForce;
  4. the same measurements on both: `loopy analyze` on each trace.csv
     (omega_ce), wall.summarize_contacts on each trace's contact columns (first contact,
     peak forces, penetration), the centroid from each trace;
  5. wall.json and wall.md in --out: both engines, their differences, the
     tolerance of each figure and whether it is met.

  python3 run_wall.py --loopy target/release/loopy --out runs/wall          # 600 s, about 8 min
  python3 run_wall.py --loopy target/debug/loopy --ci --out /tmp/wall-ci    # the CI check

--ci moves the wall to x = 0.58 (as ring-emulator/tests/world.rs does, so
that a lobe presses on it from 127 s), runs 160 s with a 2 ms MuJoCo step,
and exits non-zero when a check fails.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import loopy_mujoco as lm  # noqa: E402
import run_table as rt  # noqa: E402
import wall  # noqa: E402

LOOPY_CLI = {
    "run": ["{loopy}", "run", "--mode", "fast", "--world", "{world}", "--seconds", "{seconds}",
            "--seed", "{seed}", "--friction", "{friction}", "--servo", "{servo}",
            "--trace-every", "{trace_dt}", "--goals", "--out", "{out}"],
    # The body and the wall in one file: MuJoCo builds both from body.json.
    "export_body": rt.LOOPY_CLI["export_body"][:-2] + ["--world", "{world}", "--out", "{json}"],
    "analyze": rt.LOOPY_CLI["analyze"],
}
FRICTION, SERVO = "viscous", "stiff"
# Both traces (and so their contact columns) every 20 ms, the instants at which
# `loopy run` samples its metrics.
TRACE_DT = 0.02
WALL_WIDTH, WALL_HEIGHT = 0.2, 1.0

# The stated tolerances, fixed before the full run. Contact forces are the
# sharpest test: the same goals drive two bodies that agree within a few mm
# on the bare floor (run_table.py --ci: 5 mm), and a force grows with how
# far the servos are held off their goals by the wall (k = 5 N m/rad over
# a lever of a few links: ~1 N per 0.1 rad), so a few mm of shape are tens
# of percent of force at the first touch; the peak, where the lobe presses
# hardest, is asked within 25 %. Penetration is not compared (MuJoCo's soft
# contact against the emulator's gap-corrected impulse): both must stay
# below the 1 mm.
TOLERANCE = {
    "first_contact_s": ("abs", 2.0),       # a link within 5 mm of the wall
    "first_force_s": ("abs", 2.0),         # a normal force above 1 mN
    "peak_force_n": ("rel", 0.25),         # the largest force on one link
    "peak_total_force_n": ("rel", 0.25),   # the largest total normal force
    "omega_ce": ("rel", 0.05),
    "clearance_change_m": ("abs", 0.01),   # how much further the centroid ends from the wall
    # Set after the first full run, to tell the wall's part from the bare
    # floor's (docs/validation.md, "The wall"): the clearance change over
    # each engine's own bare-floor run (a peg 100 m away), at the window's
    # start and at the end, and the impulse the wall gave to each.
    "push_mid_m": ("abs", 0.01),
    "push_m": ("abs", 0.01),
    "normal_impulse_mid_n_s": ("rel", 0.25),
    "normal_impulse_n_s": ("rel", 0.25),
}
SET_AFTER_THE_FIRST_RUN = {"push_mid_m", "push_m", "normal_impulse_mid_n_s", "normal_impulse_n_s"}
# The bare floor of the baseline: the compliant model needs a world, so a
# peg far away.
BASELINE_TOML = '[[obstacle]]\nshape = "circle"\ncenter = [100.0, 0.0]\nradius = 0.1\n'
MAX_PENETRATION_M = 1e-3


def wall_toml(x_left: float, contact_friction: float | None = None) -> str:
    cx = x_left + WALL_WIDTH / 2
    mu = "" if contact_friction is None else f"contact_friction = {contact_friction:g}\n"
    return (f'[[obstacle]]\nshape = "box"\ncenter = [{cx:.6g}, 0.0]\n'
            f'size = [{WALL_WIDTH:g}, {WALL_HEIGHT:g}]\n{mu}')


def centroids(trace: str, times: list[float]) -> list:
    """The cells' centroid in a trace.csv at the first row at or after
    each of `times` (ascending; the last row for a time past the end)."""
    out, want, last = [], list(times), None
    with open(trace) as f:
        # The cells' columns, before any contact columns (wall.sample_columns).
        n = sum(1 for c in f.readline().strip().split(",") if re.fullmatch(r"x\d+", c))

        def centroid(line):
            return np.array([float(x) for x in line.split(",")])[1:1 + 3 * n].reshape(-1, 3)[:, :2].mean(axis=0)
        for line in f:
            last = line
            if want and float(line[:line.index(",")]) >= want[0] - 1e-9:
                c = centroid(line)
                while want and float(line[:line.index(",")]) >= want[0] - 1e-9:
                    out.append(c)
                    want.pop(0)
    if want and last is not None:
        out += [centroid(last)] * len(want)
    return out


def centroid_figures(trace: str, center: tuple, mid: float | None = None) -> dict:
    """The cells' centroid at the start, at `mid` and at the end of a
    trace.csv, and how its distance to the wall's centre (the emulator's
    clearance) changes from the start to each."""
    c0, cm, c1 = centroids(trace, [0.0, mid if mid is not None else math.inf, math.inf])
    cc = np.array(center)
    d0, dm, d1 = (float(np.linalg.norm(c - cc)) for c in (c0, cm, c1))
    return {"centroid_start": c0.tolist(), "centroid_end": c1.tolist(),
            "displacement_m": float(np.linalg.norm(c1 - c0)),
            "clearance_start_m": d0, "clearance_end_m": d1, "clearance_change_m": d1 - d0,
            "clearance_change_mid_m": dm - d0}


def compare(emu: dict, mj: dict) -> list[dict]:
    """One row per figure: both values, the difference, the tolerance, met or not."""
    rows = []
    for key, (kind, tol) in TOLERANCE.items():
        if key not in emu and key not in mj:
            continue
        a, b = emu.get(key), mj.get(key)
        row = {"figure": key + (" *" if key in SET_AFTER_THE_FIRST_RUN else ""), "emulator": a, "mujoco": b,
               "tolerance": fmt(tol, key).lstrip("+") if kind == "abs" else f"{100 * tol:g} %"}
        if a is None or b is None:
            row.update({"difference": None, "met": a is None and b is None})
        elif kind == "abs":
            row.update({"difference": b - a, "met": abs(b - a) <= tol})
        else:
            rel = (b - a) / abs(a) if a != 0 else (0.0 if b == 0 else math.inf)
            row.update({"difference": rel, "met": abs(rel) <= tol})
        row["kind"] = kind
        rows.append(row)
    for name, fig in (("emulator", emu), ("mujoco", mj)):
        p = fig["max_penetration_m"]
        rows.append({"figure": f"max_penetration_m ({name})",
                     "emulator": p if name == "emulator" else None, "mujoco": p if name == "mujoco" else None,
                     "difference": None, "tolerance": f"<= {MAX_PENETRATION_M * 1e3:g} mm", "kind": "bound",
                     "met": p <= MAX_PENETRATION_M})
    return rows


def figures(trace: str, analysis: str, center: tuple, mid: float, baseline_trace: str | None) -> dict:
    out = wall.summarize_contacts(trace)
    out["normal_impulse_mid_n_s"] = wall.summarize_contacts(trace, until=mid)["normal_impulse_n_s"]
    out.update(centroid_figures(trace, center, mid))
    out.update(rt.analysis_fields(analysis))
    if baseline_trace:
        b = centroid_figures(baseline_trace, center, mid)
        out.update({"baseline_clearance_change_mid_m": b["clearance_change_mid_m"],
                    "baseline_clearance_change_m": b["clearance_change_m"],
                    "push_mid_m": out["clearance_change_mid_m"] - b["clearance_change_mid_m"],
                    "push_m": out["clearance_change_m"] - b["clearance_change_m"]})
    return out


def fmt(x, key: str) -> str:
    if x is None:
        return "none"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if key.endswith("_n_s"):
        return f"{x:.3f} N s"
    if key.endswith("_s"):
        return f"{x:.2f} s"
    if key.endswith("_n"):
        return f"{x:.3f} N"
    if key.endswith("_m"):
        return f"{x * 1e3:.3f} mm"
    return f"{x:+.5f}"


def write_tables(out: str, result: dict) -> str:
    lines = [f"Wall from x = {result['wall_x']:g} m, {result['seconds']:g} s, omega_ce over "
             f"[{result['window'][0]:g}, {result['window'][1]:g}] s; emulator `{result['emulator_model']}`, "
             f"MuJoCo `{result['mujoco_model']}` ({result['mujoco']}, {result['timestep'] * 1e3:g} ms step).", "",
             "| figure | emulator | MuJoCo | difference | tolerance | met |",
             "|---|---|---|---|---|---|"]
    for r in result["comparison"]:
        k = r["figure"].split(" ")[0]
        if r["difference"] is None:
            diff = ""
        elif r["kind"] == "rel":
            diff = f"{100 * r['difference']:+.1f} %"
        else:
            diff = fmt(r["difference"], k).replace("+", "")
        lines.append(f"| {r['figure']} | {fmt(r['emulator'], k) if r['emulator'] is not None else ''} | "
                     f"{fmt(r['mujoco'], k) if r['mujoco'] is not None else ''} | {diff} | {r['tolerance']} | "
                     f"{'yes' if r['met'] else 'NO'} |")
    e, m = result["emulator"], result["mujoco_figures"]
    lines += ["", f"Links within 5 mm of the wall: emulator {e['links']}, MuJoCo {m['links']}. "
              f"Rows (every {TRACE_DT:g} s) with a force on the wall: emulator {e['pressed_rows']}, "
              f"MuJoCo {m['pressed_rows']}; mean total force then {e['mean_total_force_n']:.3f} N "
              f"and {m['mean_total_force_n']:.3f} N. Every substep: peak force at one link "
              f"{e['substep_peak_force_n']:.3f} N and {m['substep_peak_force_n']:.3f} N, "
              f"deepest penetration {e['substep_max_penetration_m'] * 1e3:.3f} mm and "
              f"{m['substep_max_penetration_m'] * 1e3:.3f} mm."]
    if result["baseline"]:
        lines += ["", f"Bare floor (a peg 100 m away), clearance change to the window's start and to the end: "
                  f"emulator {e['baseline_clearance_change_mid_m'] * 1e3:+.1f} and "
                  f"{e['baseline_clearance_change_m'] * 1e3:+.1f} mm, MuJoCo "
                  f"{m['baseline_clearance_change_mid_m'] * 1e3:+.1f} and {m['baseline_clearance_change_m'] * 1e3:+.1f} mm. "
                  "push = the wall run's clearance change minus the bare floor's."]
    if any(r["figure"].endswith("*") for r in result["comparison"]):
        lines += ["", "\\* figures and tolerances set after the first full run (run_wall.py, SET_AFTER_THE_FIRST_RUN)."]
    lines += ["", "Contact spells (a link within 5 mm of the wall):", "",
              "| engine | from (s) | to (s) | rows with force | peak total force (N) | impulse (N s) |",
              "|---|---|---|---|---|---|"]
    for name in ("emulator", "mujoco"):
        for ep in result["episodes"][name]:
            lines.append(f"| {name} | {ep['start_s']:.2f} | {ep['end_s']:.2f} | {ep['pressed_rows']} | "
                         f"{ep['peak_total_force_n']:.3f} | {ep['normal_impulse_n_s']:.3f} |")
    text = "\n".join(lines) + "\n"
    w = lm.AtomicWriter(os.path.join(out, "wall.md"))
    w.write(text)
    w.commit()
    lm.write_json_atomic(os.path.join(out, "wall.json"), result)
    return text


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--loopy", required=True, help="path of the loopy binary")
    ap.add_argument("--out", default="runs/wall")
    ap.add_argument("--ci", action="store_true", help="the wall at x = 0.58, 160 s, 2 ms MuJoCo step")
    ap.add_argument("--seconds", type=float, help="robot seconds (default 600; --ci: 160)")
    ap.add_argument("--wall-x", type=float, help="the wall's face towards the ring, m (default 0.6; --ci: 0.58)")
    ap.add_argument("--window-from", type=float, default=0.5, help="omega_ce from this fraction of the run")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timestep", type=float, help="MuJoCo step (default 1 ms; --ci: 2 ms)")
    ap.add_argument("--contact-friction", type=float,
                    help="the wall's Coulomb coefficient against a link (default: the world file's 0.3)")
    ap.add_argument("--resume", action="store_true", help="keep the runs and replays already written")
    ap.add_argument("--baseline", type=lambda s: s.lower() in ("1", "true", "yes"),
                    help="also run both engines on the bare floor (a peg 100 m away), to tell the wall's push "
                         "from the floor's drift: true/false (default true; --ci: false)")
    a = ap.parse_args(argv)
    if lm.mujoco is None:
        raise SystemExit("the mujoco package is missing: pip install -r validation/mujoco/requirements.txt")
    a.seconds = a.seconds or (160.0 if a.ci else 600.0)
    a.wall_x = a.wall_x if a.wall_x is not None else (0.58 if a.ci else 0.6)
    a.timestep = a.timestep or (0.002 if a.ci else 0.001)
    if a.baseline is None:
        a.baseline = not a.ci
    started = time.time()
    os.makedirs(a.out, exist_ok=True)
    log = os.path.join(a.out, "commands.log")
    world = os.path.join(a.out, "wall.toml")
    with open(world, "w") as f:
        f.write(wall_toml(a.wall_x, a.contact_friction))
    obstacles = tuple(wall.read_world(world))
    center = obstacles[0].center
    emu_dir = os.path.join(a.out, "emulator")
    if not (a.resume and os.path.exists(os.path.join(emu_dir, "summary.json"))):
        rt.sh(rt.fill(LOOPY_CLI["run"], loopy=a.loopy, world=world, seconds=f"{a.seconds:g}", seed=a.seed,
                      friction=FRICTION, servo=SERVO, trace_dt=f"{TRACE_DT:g}", out=emu_dir), log)
    body_json = os.path.join(a.out, "body.json")
    rt.sh(rt.fill(LOOPY_CLI["export_body"], loopy=a.loopy, friction=FRICTION, servo=SERVO, world=world,
                  json=body_json), log)
    body = lm.load_body(body_json)
    if lm.body_world(body, None) != obstacles:
        raise SystemExit(f"{body_json}: its world is not {world}'s")
    opt = lm.ModelOptions(timestep=a.timestep)
    mj_dir = os.path.join(a.out, "mujoco")
    os.makedirs(mj_dir, exist_ok=True)
    mj_trace = os.path.join(mj_dir, "trace.csv")
    replay_json = os.path.join(mj_dir, "replay.json")
    if not (a.resume and os.path.exists(replay_json)):
        s = lm.replay(os.path.join(emu_dir, "goals.csv"), body, opt, mj_trace, trace_dt=TRACE_DT,
                      obstacles=obstacles)
        lm.write_json_atomic(replay_json, s)
    with open(replay_json) as f:
        replay_summary = json.load(f)
    baselines = {"emulator": None, "mujoco": None}
    if a.baseline:
        peg = os.path.join(a.out, "baseline.toml")
        with open(peg, "w") as f:
            f.write(BASELINE_TOML)
        base_dir = os.path.join(a.out, "baseline-emulator")
        if not (a.resume and os.path.exists(os.path.join(base_dir, "trace.csv"))):
            rt.sh(rt.fill(LOOPY_CLI["run"], loopy=a.loopy, world=peg, seconds=f"{a.seconds:g}", seed=a.seed,
                          friction=FRICTION, servo=SERVO, trace_dt=f"{TRACE_DT:g}", out=base_dir), log)
        baselines["emulator"] = os.path.join(base_dir, "trace.csv")
        # The goals do not depend on the body (fast mode, no light), so
        # the wall run's goals are the bare floor's: MuJoCo replays them
        # without an obstacle.
        base_mj = os.path.join(a.out, "baseline-mujoco")
        os.makedirs(base_mj, exist_ok=True)
        baselines["mujoco"] = os.path.join(base_mj, "trace.csv")
        if not (a.resume and os.path.exists(os.path.join(base_mj, "replay.json"))):
            s = lm.replay(os.path.join(emu_dir, "goals.csv"), body, opt, baselines["mujoco"], trace_dt=TRACE_DT)
            lm.write_json_atomic(os.path.join(base_mj, "replay.json"), s)
    window = (a.seconds * a.window_from, a.seconds)
    models = {"emulator": "emulator-viscous-stiff-wall", "mujoco": "mujoco-viscous-wall"}
    traces = {"emulator": os.path.join(emu_dir, "trace.csv"), "mujoco": mj_trace}
    figs = {}
    for name in ("emulator", "mujoco"):
        js = os.path.join(os.path.dirname(traces[name]), "analysis.json")
        rt.sh(rt.fill(LOOPY_CLI["analyze"], loopy=a.loopy, trace=traces[name], json=js, model=models[name],
                      **{"from": f"{window[0]:g}", "to": f"{window[1]:g}"}), log)
        figs[name] = figures(traces[name], js, center, window[0], baselines[name])
    with open(os.path.join(emu_dir, "summary.json")) as f:
        emu_world = json.load(f)["world"]
    # The figures over every substep, as each engine's own summary gives them.
    figs["emulator"].update({"links": emu_world["contacts"][0]["links"] if emu_world["contacts"] else [],
                             "substep_peak_force_n": emu_world["peak_force_n"],
                             "substep_max_penetration_m": emu_world["max_penetration_m"]})
    mw = replay_summary["world"]
    figs["mujoco"].update({"links": mw["links"], "substep_peak_force_n": mw["peak_force_n"],
                           "substep_max_penetration_m": mw["max_penetration_m"]})
    result = {"wall_x": a.wall_x, "wall": {"center": list(center), "size": [WALL_WIDTH, WALL_HEIGHT]},
              "seconds": a.seconds, "window": list(window), "baseline": a.baseline, "seed": a.seed, "timestep": a.timestep,
              "mujoco": "mujoco " + lm.mujoco.__version__, "emulator_model": models["emulator"],
              "mujoco_model": models["mujoco"], "emulator": figs["emulator"], "mujoco_figures": figs["mujoco"],
              "comparison": compare(figs["emulator"], figs["mujoco"]),
              "episodes": {name: wall.contact_episodes(traces[name]) for name in ("emulator", "mujoco")},
              "replay_wall_s": replay_summary["wall_s"], "wall_s": time.time() - started}
    print(write_tables(a.out, result))
    failed = [r["figure"] for r in result["comparison"] if not r["met"]]
    print(f"wrote {a.out}/wall.md and wall.json in {time.time() - started:.0f} s")
    if a.ci:
        errs = ci_checks(figs)
        for e in errs:
            print("FAIL:", e)
        print(f"{9 - len(errs)} passed, {len(errs)} failed")
        if errs:
            sys.exit(1)
    elif failed:
        print("outside the tolerance:", ", ".join(failed))


def ci_checks(figs: dict) -> list[str]:
    """What --ci asserts: both engines see a link touch the wall and press
    on it, neither lets it in by more than 1 mm, the first contact and the
    peak forces (at one link, and in total) agree within TOLERANCE,
    omega_ce is finite."""
    errs = []
    e, m = figs["emulator"], figs["mujoco"]
    for name, f in (("emulator", e), ("mujoco", m)):
        if f["first_force_s"] is None:
            errs.append(f"{name}: no link pressed on the wall")
        if not f["max_penetration_m"] <= MAX_PENETRATION_M:
            errs.append(f"{name}: penetration {f['max_penetration_m'] * 1e3:.3f} mm > 1 mm")
        if not math.isfinite(f["omega_ce"]):
            errs.append(f"{name}: omega_ce = {f['omega_ce']!r}")
    for r in compare(e, m):
        if r["figure"] in ("first_contact_s", "peak_force_n", "peak_total_force_n") and not r["met"]:
            errs.append(f"{r['figure']}: emulator {r['emulator']}, MuJoCo {r['mujoco']}, tolerance {r['tolerance']}")
    return errs


if __name__ == "__main__":
    main()
