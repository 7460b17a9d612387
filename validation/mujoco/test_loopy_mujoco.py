"""Tests of the MuJoCo replay (python3 -m pytest validation/mujoco; about 10 s)."""
import json
import math
import os

import numpy as np
import pytest

import loopy_mujoco as lm

N = 36
L = 0.1


def body(tmp_path, **kw):
    b = dict(lm.BODY_DEFAULTS)
    b.update(kw)
    p = tmp_path / "body.json"
    p.write_text(json.dumps(b))
    return lm.load_body(str(p))


def write_goals(path, rows, n=N, off=()):
    """A travelling 3-lobe wave of amplitude 0.25 rad, one row per 10 ms."""
    lines = ["t," + ",".join(f"goal{i}" for i in range(n)) + "," + ",".join(f"on{i}" for i in range(n))]
    for k in range(1, rows + 1):
        t = 0.01 * k
        ramp = min(1.0, t / 0.5)
        g = [2 * math.pi / n + ramp * 0.25 * math.cos(2 * math.pi * 3 * i / n - 2.0 * t) for i in range(n)]
        on = [0 if i in off else 1 for i in range(n)]
        lines.append(f"{t:.2f}," + ",".join(repr(x) for x in g) + "," + ",".join(map(str, on)))
    path.write_text("\n".join(lines) + "\n")


def test_initial_ring_is_the_emulators_regular_polygon(tmp_path):
    r = lm.Ring(body(tmp_path, friction="coulomb"), lm.ModelOptions())
    p = r.positions()
    apothem = L / (2 * math.tan(math.pi / N))
    # Body::circle: link 0 along +x, joint 0 at (-l/2, -apothem), CCW.
    assert np.allclose(p[0], [-L / 2, -apothem], atol=1e-12)
    assert np.allclose(p[1], [L / 2, -apothem], atol=1e-12)
    assert np.allclose(np.linalg.norm(p, axis=1), L / (2 * math.sin(math.pi / N)), atol=1e-9)
    assert np.allclose(r.thetas(), 2 * math.pi / N)
    assert r.closure_gap() < 1e-12


def test_a_ring_at_rest_stays_at_rest_on_contacts(tmp_path):
    r = lm.Ring(body(tmp_path, friction="coulomb", servo="torque-limited"), lm.ModelOptions())
    p0 = r.positions()
    for _ in range(50):
        r.advance(np.full(N, 2 * math.pi / N), 0.01)
    assert np.max(np.linalg.norm(r.positions() - p0, axis=1)) < 1e-4


@pytest.mark.parametrize("friction,model", [("viscous", "contacts"), ("coulomb", "uniform")])
def test_replay_writes_an_emulator_trace_and_keeps_the_ring_closed(tmp_path, friction, model):
    g = tmp_path / "goals.csv"
    write_goals(g, 200, off={5, 6})
    b = body(tmp_path, friction=friction, servo="torque-limited")
    out = tmp_path / "trace.csv"
    s = lm.replay(str(g), b, lm.ModelOptions(coulomb_model=model), str(out), trace_dt=0.05)
    lines = out.read_text().splitlines()
    assert lines[0] == "t," + ",".join(f"x{i},y{i},theta{i}" for i in range(N))
    assert len(lines) == 1 + 1 + 40  # header, t = 0, every 0.05 s to 2 s
    row = np.array([float(x) for x in lines[-1].split(",")])
    assert row[0] == pytest.approx(2.0)
    xyz = row[1:].reshape(N, 3)
    # Links keep their length and the angles keep the winding.
    d = np.linalg.norm(np.roll(xyz[:, :2], -1, axis=0) - xyz[:, :2], axis=1)
    assert np.allclose(d, L, atol=2e-5)
    assert abs(xyz[:, 2].sum() - 2 * math.pi) < 5e-3
    assert s["closure_angle_max_rad"] < 5e-3 and s["closure_gap_max_m"] < 1e-4
    assert not [f for f in os.listdir(tmp_path) if f.startswith(".partial")]
    # The enabled joints follow the wave; the limp ones (5, 6) are pushed
    # around by their neighbours but stay inside the joint limit.
    dev = np.abs(xyz[:, 2] - 2 * math.pi / N)
    on = np.ones(N, dtype=bool)
    on[[5, 6]] = False
    assert 0.1 < np.max(dev[on]) < 0.4
    assert np.max(np.abs(xyz[~on, 2])) < 2.2 + 0.1


def test_limp_servos_have_no_stiffness_and_no_damping(tmp_path):
    r = lm.Ring(body(tmp_path), lm.ModelOptions())
    on = np.ones(N, dtype=bool)
    on[3] = False
    r.set_enabled(on)
    assert r.m.actuator_gainprm[3, 0] == 0 and r.m.actuator_biasprm[3, 1] == 0
    assert r.m.dof_damping[r.jnt_dadr[3]] == 0
    assert r.m.actuator_gainprm[4, 0] == 5.0 and r.m.dof_damping[r.jnt_dadr[4]] == 0.6
    r.set_enabled(np.ones(N, dtype=bool))
    assert r.m.actuator_gainprm[3, 0] == 5.0 and r.m.dof_damping[r.jnt_dadr[3]] == 0.6


def test_bad_inputs_are_refused(tmp_path):
    g = tmp_path / "goals.csv"
    g.write_text("t,goal0,goal1,on1,on0\n0.01,0,0,1,1\n")
    with pytest.raises(SystemExit, match="header"):
        lm.read_goals(str(g))
    p = tmp_path / "b.json"
    p.write_text(json.dumps({"friction": "sticky"}))
    with pytest.raises(SystemExit, match="friction"):
        lm.load_body(str(p))
    p.write_text(json.dumps({"mass_kg": 1}))
    with pytest.raises(SystemExit, match="unknown"):
        lm.load_body(str(p))
