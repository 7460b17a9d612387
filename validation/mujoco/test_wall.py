"""Tests of the wall in MuJoCo (wall.py, run_wall.py); no loopy binary needed."""
import json
import math

import numpy as np
import pytest

import loopy_mujoco as lm
import run_wall
import wall

N = 36
L = 0.1
APOTHEM = L / (2 * math.tan(math.pi / N))  # link 9 stands at x = APOTHEM at t = 0


def viscous_stiff(tmp_path):
    p = tmp_path / "body.json"
    p.write_text(json.dumps({"friction": "viscous", "servo": "stiff"}))
    return lm.load_body(str(p))


def box(x_left, **kw):
    return wall.Obstacle(shape="box", center=(x_left + 0.1, 0.0), size=(0.2, 1.0), **kw)


def test_the_issues_wall_reads_as_a_box():
    obs = wall.parse_world(run_wall.wall_toml(0.6))
    assert obs == [wall.Obstacle(shape="box", center=(0.7, 0.0), size=(0.2, 1.0), angle_deg=0.0,
                                 contact_friction=0.3)]
    obs = wall.parse_world('[[obstacle]]\nshape = "circle"\ncenter = [1, 2]\nradius = 0.1\n'
                           'contact_friction = 0.5\n[light]\nposition = [2.0, 0.0]\n')
    assert obs[0].shape == "circle" and obs[0].radius == 0.1 and obs[0].contact_friction == 0.5


@pytest.mark.parametrize("text,match", [
    ('[[obstacle]]\nshape = "polygon"\npoints = [[1, 0], [2, 0], [2, 1]]\n', "shape"),
    ('[[obstacle]]\nshape = "box"\ncenter = [1, 0]\nsize = [1, 1]\nmovable = true\nmass = 1\n', "movable"),
    ('[[patch]]\npoints = [[1, 0], [2, 0], [2, 1]]\nfriction = "coulomb"\ncoefficient = 0.8\n', "patch"),
    ('[slope]\nangle_deg = 3.0\n', "slope"),
    ('[[obstacle]]\nshape = "box"\ncenter = [1, 0]\nsize = [1, 1]\ncolour = 3\n', "unknown"),
    ('[[obstacle]]\nshape = "box"\ncenter = [1, 0]\n', "size"),
    ('[[obstacle]]\nshape = "circle"\ncenter = [1, 0]\nradius = -0.1\n', "radius"),
    ('[[obstacle]\n', "TOML"),
])
def test_what_the_replay_cannot_model_is_refused_by_name(text, match):
    with pytest.raises(SystemExit, match=match):
        wall.parse_world(text)


def test_the_world_body_json_carries_is_the_replays_and_one_world_only(tmp_path):
    text = run_wall.wall_toml(0.6)
    p = tmp_path / "body.json"
    p.write_text(json.dumps({"friction": "viscous", "servo": "stiff", "world": text}))
    body = lm.load_body(str(p))
    assert lm.body_world(body, None) == tuple(wall.parse_world(text))
    w = tmp_path / "wall.toml"
    w.write_text(text)
    with pytest.raises(SystemExit, match="carries a world already"):
        lm.body_world(body, str(w))
    assert lm.body_world(viscous_stiff(tmp_path), str(w)) == tuple(wall.parse_world(text))
    p.write_text(json.dumps({"world": '[[obstacle]]\nshape = "polygon"\n'}))
    with pytest.raises(SystemExit, match=r"body.json\[world\]"):
        lm.body_world(lm.load_body(str(p)), None)
    p.write_text(json.dumps({"world": 3}))
    with pytest.raises(SystemExit, match="world must be"):
        lm.load_body(str(p))


def test_obstacles_are_shrunk_by_the_link_capsules_radius():
    opt = lm.ModelOptions(wall_capsule_radius=0.005)
    xml = wall.obstacle_geoms([box(0.6), wall.Obstacle(shape="circle", center=(0, 1), radius=0.1)], opt)
    assert 'size="0.095 0.495 0.1"' in xml and 'pos="0.7 0 0"' in xml
    assert 'type="cylinder"' in xml and 'size="0.095 0.1"' in xml
    assert f'conaffinity="{wall.WALL_BIT}"' in xml and 'friction="0.3 0 0"' in xml
    assert 'friction="0 0 0"' in wall.link_capsule(0.1, 0.005)
    with pytest.raises(SystemExit, match="thinner"):
        wall.obstacle_geoms([wall.Obstacle(shape="box", center=(1, 0), size=(0.008, 1.0))], opt)


def test_a_wall_within_the_margin_is_a_contact_without_force(tmp_path):
    # 3 mm from link 9's axis: the emulator's contact (within 5 mm), no
    # force. Links 8 and 10 end and start on that line too: link 10's start
    # counts, link 8's far end is link 9's (as in the emulator).
    r = lm.Ring(viscous_stiff(tmp_path), lm.ModelOptions(), (box(APOTHEM + 0.003),))
    r.advance(np.full(N, 2 * math.pi / N), 0.01)
    r.wall.end_step(r.d, 0.01)
    assert r.wall.near == {(9, 0), (10, 0)}
    assert r.wall.normal == {} and r.wall.first_contact_s == 0.01 and r.wall.first_force_s is None
    # 8 mm: nothing.
    r = lm.Ring(viscous_stiff(tmp_path), lm.ModelOptions(), (box(APOTHEM + 0.008),))
    r.advance(np.full(N, 2 * math.pi / N), 0.01)
    r.wall.end_step(r.d, 0.01)
    assert r.wall.near == set() and r.wall.contact_steps == 0


def test_a_wall_pushes_a_link_it_overlaps_out_along_its_normal(tmp_path):
    # The wall's face 1 mm inside link 9's axis: MuJoCo pushes link 9 (and
    # the ring) towards -x with a positive normal force, and the
    # penetration goes.
    r = lm.Ring(viscous_stiff(tmp_path), lm.ModelOptions(), (box(APOTHEM - 0.001),))
    x0 = r.positions()[:, 0].mean()
    r.advance(np.full(N, 2 * math.pi / N), 0.01)
    r.wall.end_step(r.d, 0.01)
    w = r.wall.summary()
    assert 9 in w["links"] and w["links_pressed"] and set(w["links_pressed"]) <= {8, 9, 10}
    assert w["peak_force_n"] > 0 and w["max_penetration_m"] == pytest.approx(0.001, abs=1e-4)
    assert r.d.ncon > 0 and all(r.d.contact[c].friction[0] == pytest.approx(0.3) for c in range(r.d.ncon))
    for _ in range(30):
        r.advance(np.full(N, 2 * math.pi / N), 0.01)
    assert r.positions()[:, 0].mean() < x0 - 1e-4
    assert np.max(r.positions()[:, 0]) < APOTHEM - 0.001 + 1e-4
    assert r.wall.depth < 1e-4
    assert all(v >= 0 for v in r.wall.normal.values())


def test_replay_writes_the_emulators_contact_columns(tmp_path):
    from test_loopy_mujoco import write_goals
    g = tmp_path / "goals.csv"
    write_goals(g, 100)
    out = tmp_path / "trace.csv"
    s = lm.replay(str(g), viscous_stiff(tmp_path), lm.ModelOptions(), str(out), trace_dt=0.05,
                  obstacles=(box(APOTHEM + 0.003),))
    lines = out.read_text().splitlines()
    assert lines[0] == (lm.trace_header(N) + ",contacts,normal_force_n,tangent_force_n,peak_force_n,"
                        "penetration_m,obstacle0_x,obstacle0_y,obstacle0_turn")
    assert len(lines) == 2 + 20 and all(len(r.split(",")) == 1 + 3 * N + 8 for r in lines)
    assert s["world"]["contact_steps"] > 0 and s["world"]["obstacles"] == 1
    f = wall.summarize_contacts(str(out))
    assert f["rows"] == 21 and f["first_contact_s"] == pytest.approx(0.05)


def test_contact_figures(tmp_path):
    p = tmp_path / "trace.csv"
    p.write_text("t,x0,y0,theta0," + ",".join(wall.sample_columns(1)) + "\n"
                 "0.02,0,0,0,0,0,0,0,0,0.7,0,0\n"
                 "0.04,0,0,0,1,0,0,0,0,0.7,0,0\n"
                 "0.06,0,0,0,2,1.5,0.2,1.2,0.0001,0.7,0,0\n"
                 "0.08,0,0,0,1,0.5,0,0.5,0.0002,0.7,0,0\n")
    f = wall.summarize_contacts(str(p))
    assert f["first_contact_s"] == 0.04 and f["first_force_s"] == 0.06
    assert f["contact_rows"] == 3 and f["pressed_rows"] == 2
    assert f["peak_force_n"] == 1.2 and f["peak_total_force_n"] == 1.5 and f["max_penetration_m"] == 0.0002
    assert f["mean_total_force_n"] == pytest.approx(1.0)
    p.write_text("t,x0,y0,theta0\n")
    with pytest.raises(SystemExit, match="no contact columns"):
        wall.summarize_contacts(str(p))


def test_the_comparison_applies_each_tolerance():
    emu = {"first_contact_s": 157.0, "first_force_s": 160.0, "peak_force_n": 4.0, "peak_total_force_n": 4.0,
           "omega_ce": 0.0078, "clearance_change_m": 0.040, "max_penetration_m": 2e-4}
    mj = dict(emu, first_contact_s=158.5, peak_force_n=5.2, omega_ce=0.0080, clearance_change_m=0.020,
              first_force_s=None, max_penetration_m=1.5e-3)
    rows = {r["figure"]: r for r in run_wall.compare(emu, mj)}
    assert rows["first_contact_s"]["met"] and rows["first_contact_s"]["difference"] == pytest.approx(1.5)
    assert not rows["peak_force_n"]["met"] and rows["peak_force_n"]["difference"] == pytest.approx(0.3)
    assert rows["omega_ce"]["met"] and rows["peak_total_force_n"]["met"]
    assert not rows["clearance_change_m"]["met"] and not rows["first_force_s"]["met"]
    assert rows["max_penetration_m (emulator)"]["met"] and not rows["max_penetration_m (mujoco)"]["met"]
    # Both zero is agreement; the baseline's figures only when it ran.
    zero = {r["figure"]: r for r in run_wall.compare(dict(emu, normal_impulse_n_s=0.0), dict(mj, normal_impulse_n_s=0.0))}
    assert zero["normal_impulse_n_s *"]["met"] and "push_m *" not in zero


def test_centroid_figures_of_a_trace(tmp_path):
    p = tmp_path / "trace.csv"
    p.write_text(lm.trace_header(3) + "\n"
                 "0.000000,0,0,0,1,0,0,0,1,0\n"
                 "0.020000,-0.1,0,0,0.9,0,0,-0.1,1,0\n")
    c = run_wall.centroid_figures(str(p), (2.0, 0.0))
    assert c["centroid_start"] == pytest.approx([1 / 3, 1 / 3])
    assert c["displacement_m"] == pytest.approx(0.1)
    assert c["clearance_change_m"] == pytest.approx(math.hypot(2 - 7 / 30, 1 / 3) - math.hypot(2 - 1 / 3, 1 / 3))
    assert run_wall.centroid_figures(str(p), (2.0, 0.0), mid=0.01)["clearance_change_mid_m"] == c["clearance_change_m"]


def test_contact_episodes(tmp_path):
    p = tmp_path / "trace.csv"
    p.write_text("t,x0,y0,theta0," + ",".join(wall.sample_columns(0)) + "\n"
                 "0.02,0,0,0,0,0,0,0,0\n0.04,0,0,0,1,0,0,0,0\n0.06,0,0,0,1,2,0,2,0\n"
                 "0.08,0,0,0,0,0,0,0,0\n0.10,0,0,0,1,1,0,1,0\n")
    ep = wall.contact_episodes(str(p))
    assert [(e["start_s"], e["end_s"], e["pressed_rows"]) for e in ep] == [(0.04, 0.06, 1), (0.10, 0.10, 1)]
    assert ep[0]["normal_impulse_n_s"] == pytest.approx(0.04) and ep[1]["peak_total_force_n"] == 1.0


def test_a_force_at_a_joint_is_the_link_that_starts_there(tmp_path):
    # A face square to joint 9's radius, 0.5 mm inside it: links 8 and 9
    # both touch at their shared joint, and the force is link 9's alone
    # (the emulator's one contact per point, a link's far end being the
    # next link's).
    r = lm.Ring(viscous_stiff(tmp_path), lm.ModelOptions(), ())
    p9 = r.positions()[9]
    u = p9 / np.linalg.norm(p9)
    c = u * (np.linalg.norm(p9) - 0.0005 + 0.1)
    face = wall.Obstacle(shape="box", center=tuple(c), size=(0.2, 1.0), angle_deg=math.degrees(math.atan2(u[1], u[0])))
    r = lm.Ring(viscous_stiff(tmp_path), lm.ModelOptions(), (face,))
    r.advance(np.full(N, 2 * math.pi / N), 0.01)
    capsule_links = {r.wall.capsule_of_geom[int(g)][1] for con in (r.d.contact[i] for i in range(r.d.ncon))
                     for g in con.geom if int(g) in r.wall.capsule_of_geom}
    assert capsule_links == {8, 9}
    assert set(r.wall.normal) == {(9, 0)} and r.wall.normal[(9, 0)] > 0


def test_a_circle_pushes_too(tmp_path):
    # A disc 1 mm into link 9's middle from outside the ring.
    peg = wall.Obstacle(shape="circle", center=(APOTHEM + 0.1 - 0.001, 0.0), radius=0.1)
    r = lm.Ring(viscous_stiff(tmp_path), lm.ModelOptions(), (peg,))
    r.advance(np.full(N, 2 * math.pi / N), 0.01)
    r.wall.end_step(r.d, 0.01)
    w = r.wall.summary()
    assert w["links_pressed"] == [9] and w["peak_force_n"] > 0
    assert w["max_penetration_m"] == pytest.approx(0.001, abs=2e-4)
