#!/usr/bin/env python3
"""Replay a Loopy goal schedule through a MuJoCo rigid-body model of the ring.

Inputs (the contract with the Rust side, see README.md):
  body.json  -- the emulator's BodyConfig fields (plus mass_per_cell_kg, gravity)
  goals.csv  -- t,goal0..goal{N-1},on0..on{N-1}, one row per 10 ms body step
Output:
  trace.csv  -- t,x0,y0,theta0,... (the emulator's trace format), written
                atomically, plus an optional replay summary (JSON).

Subcommands:
  replay  goals.csv + body.json -> trace.csv (+ --summary replay.json)
  mjcf    body.json -> the MJCF model (to look at it, or load it in `simulate`)

Everything MuJoCo needs that BodyConfig does not have is an option here with a
documented default (ModelOptions). Run `loopy_mujoco.py replay -h`.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass

import numpy as np

import wall

try:
    import mujoco
except ImportError:  # pragma: no cover - told to the user below
    mujoco = None

TAU = 2.0 * math.pi

# The BodyConfig fields of body.json, with the emulator's defaults
# (ring-emulator/src/body/mod.rs). mass_per_cell_kg and gravity_m_s2 are new:
# the quasi-static emulator has no mass.
BODY_DEFAULTS = {
    "cells": 36,
    "link_length_m": 0.1,
    "mass_per_cell_kg": 0.12,
    "friction": "viscous",
    "servo": "stiff",
    "stiffness_nm_per_rad": 5.0,
    "torque_limit_nm": 1.5,
    "servo_damping_nms_per_rad": 0.6,
    "friction_points_per_link": 4,
    "viscous_coeff_ns_per_m2": 100.0,
    "coulomb_force_n": 0.5,
    "joint_limit_rad": 2.2,
    "limit_stiffness_nm_per_rad": 20.0,
    "gravity_m_s2": 9.81,
}


def load_body(path: str) -> dict:
    with open(path) as f:
        b = json.load(f)
    unknown = set(b) - set(BODY_DEFAULTS) - {
        # Emulator-only numerics that MuJoCo does not use.
        "coulomb_eps_speed_m_s", "coulomb_iterations", "max_substep_s", "max_goal_step_rad",
        # The world's TOML text (`loopy export body --world`): body_world().
        "world",
    }
    if unknown:
        raise SystemExit(f"body.json: unknown fields {sorted(unknown)}")
    out = dict(BODY_DEFAULTS)
    out.update(b)
    if out["friction"] not in ("viscous", "coulomb"):
        raise SystemExit(f"body.json: friction must be viscous or coulomb, got {out['friction']!r}")
    if out["servo"] not in ("stiff", "torque-limited"):
        raise SystemExit(f"body.json: servo must be stiff or torque-limited, got {out['servo']!r}")
    for k in ("link_length_m", "mass_per_cell_kg", "stiffness_nm_per_rad", "torque_limit_nm",
              "viscous_coeff_ns_per_m2", "coulomb_force_n", "gravity_m_s2"):
        if not (isinstance(out[k], (int, float)) and out[k] > 0 and math.isfinite(out[k])):
            raise SystemExit(f"body.json: {k} must be a positive number, got {out[k]!r}")
    if not (0 < out["joint_limit_rad"] < math.pi):
        raise SystemExit("body.json: joint_limit_rad must be in (0, pi)")
    if not isinstance(out.get("world", ""), str):
        raise SystemExit("body.json: world must be the world file's text")
    return out


def body_world(body: dict, world_path: str | None) -> tuple:
    """The obstacles of the world body.json carries, or of the file
    `world_path`: one of the two, as `loopy replay` takes them."""
    carried = body.get("world")
    if carried is not None and world_path:
        raise SystemExit("--world: body.json carries a world already (loopy export body --world); give one of the two")
    if carried is not None:
        try:
            return tuple(wall.parse_world(carried))
        except SystemExit as e:
            raise SystemExit(f"body.json[world]: {e}".replace("body.json[world]: world: ", "body.json[world]: "))
    return tuple(wall.read_world(world_path)) if world_path else ()


@dataclass
class ModelOptions:
    """What MuJoCo needs beyond BodyConfig. Defaults are the reference model."""

    # Integration.
    timestep: float = 1e-3          # s; 10 substeps per 10 ms goal row
    integrator: str = "implicitfast"
    jacobian: str = "sparse"        # about 2x faster than dense for this deep chain
    cone: str = "elliptic"          # isotropic Coulomb cone (pyramidal = approximation)
    impratio: float = 1.0
    noslip_iterations: int = 0      # > 0 removes the soft-contact creep (see FINDINGS)
    # Geometry. An XM430 is 28.5 x 34 x 46.5 mm: a capsule of radius 15 mm
    # along each 0.1 m link is the servo plus its bracket.
    capsule_radius: float = 0.015
    # Where the floor acts: "along" = friction_points_per_link contact spheres
    # per link at the midpoint-rule points (q + 1/2)/K, as the emulator samples
    # friction (K = 0: one sphere at each joint); "capsule" = the capsule
    # itself collides (MuJoCo puts capsule-plane contacts at the two end caps,
    # i.e. at the joints).
    contacts: str = "along"
    self_collision: bool = False    # link-link contacts (the emulator has none)
    # Out-of-plane compliance (N m/rad, N m s/rad) of each joint about the
    # horizontal axis normal to the link; 0 = rigid (ideal hinges: the ring
    # is then one rigid plate out of plane and rests on a few contacts).
    pitch_stiffness: float = 0.0
    pitch_damping: float = 0.01
    # Contact softness (MuJoCo defaults).
    contact_solref: tuple = (0.02, 1.0)
    contact_solimp: tuple = (0.9, 0.95, 0.001, 0.5, 2.0)
    # Ring closure: weld of the two halves of link 0.
    # Stiff: MuJoCo's default (0.02, 1)/(0.9, 0.95) lets the halves of link 0
    # bend by 0.76 rad under servo torques (FINDINGS.md); this holds them
    # to about 1e-3 rad. timeconst 0.002 needs timestep <= 1 ms.
    closure_solref: tuple = (0.002, 1.0)
    closure_solimp: tuple = (0.99, 0.999, 0.001, 0.5, 2.0)
    # One-at-a-time experiment knobs (1 = as body.json says). mass_scale
    # scales the inertia at constant weight (gravity / mass_scale), so the
    # friction forces stay and only the dynamics change.
    mass_scale: float = 1.0
    kp_scale: float = 1.0
    # Viscous floor in the "friction": "viscous" case: frictionless, no
    # gravity, planar root, explicit -c v at the sample points ("explicit").
    viscous_planar: bool = True
    # Coulomb floor: "contacts" = MuJoCo's contacts (gravity, normal loads
    # from the contact solver); "uniform" = planar root, no contacts, the
    # emulator's law applied explicitly at the sample points with equal
    # loads: -(coulomb_force / K) v / max(|v|, coulomb_eps).
    coulomb_model: str = "contacts"
    coulomb_eps: float = 5e-3       # m/s; explicit forces need f dt / (m eps) < 2
    # Experiment: uneven loads in the uniform model. Each sample point's load
    # is its share times a gamma-distributed factor of mean 1 and this
    # coefficient of variation, drawn anew every load_redraw_s (0 = once).
    load_cv: float = 0.0
    load_redraw_s: float = 0.0
    load_seed: int = 1
    # Obstacles (--world, wall.py): each link's capsule that meets them, of
    # this radius (the obstacles are shrunk by it, so the link's axis meets
    # the real shape as the emulator's segment does), and the contact's
    # softness: stiff (timeconst 2 ms, MuJoCo raises it to 2 timesteps).
    wall_capsule_radius: float = 0.005
    wall_solref: tuple = (0.002, 1.0)
    wall_solimp: tuple = (0.99, 0.999, 0.001, 0.5, 2.0)


def _fmt(v) -> str:
    return " ".join(f"{x:g}" for x in v)


def sample_fractions(k: int) -> list[float]:
    return [0.0] if k == 0 else [(q + 0.5) / k for q in range(k)]


def link_pieces_origin(n: int, l: float) -> tuple[float, float]:
    """World position of link0b's origin (the midpoint of link 0) for the
    emulator's initial regular N-gon (Body::circle: link 0 along +x, joint 0
    at (-l/2, -apothem))."""
    apothem = l / (2.0 * math.tan(math.pi / n))
    return 0.0, -apothem


def build_mjcf(body: dict, opt: ModelOptions, obstacles: tuple = ()) -> str:
    """The MJCF text of the ring.

    Bodies: link i (1 <= i < N) starts at joint i (its body origin, where
    its hinge j{i} sits) and runs along its local +x to joint i+1. Link 0 is
    cut at its midpoint into link0b (the root: midpoint -> joint 1) and
    link0a (joint 0 -> midpoint, the child of link N-1 through hinge j0).
    A weld holds link0a to link0b: the ring closure. So every cell is a
    hinge with a position servo, and both sides of the weld carry real mass
    (a weld to a light stub is too soft in rotation: MuJoCo scales the
    constraint's regularisation by the bodies' inverse inertia).
    `obstacles` (wall.Obstacle) become fixed geoms that meet a capsule
    along each link and nothing else (wall.py).
    """
    n = int(body["cells"])
    l = float(body["link_length_m"])
    m = float(body["mass_per_cell_kg"]) * opt.mass_scale
    r = opt.capsule_radius
    viscous = body["friction"] == "viscous"
    planar = (viscous and opt.viscous_planar) or (not viscous and opt.coulomb_model == "uniform")
    # mass_scale changes the inertia only: gravity is scaled by 1/mass_scale
    # so that the weight, and with it the Coulomb friction force, stays.
    g = 0.0 if planar else float(body["gravity_m_s2"]) / opt.mass_scale
    mu = float(body["coulomb_force_n"]) / (float(body["mass_per_cell_kg"]) * float(body["gravity_m_s2"]))
    kp = float(body["stiffness_nm_per_rad"]) * opt.kp_scale
    tl = float(body["torque_limit_nm"])
    limited = body["servo"] == "torque-limited"
    b_servo = float(body["servo_damping_nms_per_rad"])
    lim = float(body["joint_limit_rad"])
    klim = float(body["limit_stiffness_nm_per_rad"])
    kpts = int(body["friction_points_per_link"])
    x0, y0 = link_pieces_origin(n, l)

    # Floor contact geoms of a link (contype 2 collides with the floor only,
    # unless self_collision).
    if viscous or planar:
        fr = "0 0 0"
        condim = 1
    else:
        fr = f"{mu:.9g} 0.005 0.0001"
        condim = 3
    ctype, caff = (1, 1) if opt.self_collision else (2, 1)
    gprops = (f'contype="{ctype}" conaffinity="{caff}" condim="{condim}" friction="{fr}" '
              f'solref="{_fmt(opt.contact_solref)}" solimp="{_fmt(opt.contact_solimp)}"')

    def piece(a: float, b: float) -> str:
        """Inertia and geoms of the part of a link from a*l to b*l, in a body
        frame whose origin is at a*l (the mass spread uniformly along the
        link: a solid cylinder of radius r)."""
        ln = (b - a) * l
        mm = m * (b - a)
        ixx = 0.5 * mm * r * r
        iyy = mm * (ln * ln / 12.0 + r * r / 4.0)
        out = [f'<inertial pos="{ln / 2:.12g} 0 0" mass="{mm:.9g}" diaginertia="{ixx:.9g} {iyy:.9g} {iyy:.9g}"/>']
        if opt.contacts == "capsule":
            out.append(f'<geom type="capsule" fromto="0 0 0 {ln:.12g} 0 0" size="{r:g}" {gprops} '
                       f'rgba=".2 .5 .8 1" mass="0"/>')
        else:
            out.append(f'<geom type="capsule" fromto="0 0 0 {ln:.12g} 0 0" size="{r * 0.98:g}" contype="0" '
                       f'conaffinity="0" rgba=".2 .5 .8 1" mass="0"/>')
            for f in sample_fractions(kpts):
                if a - 1e-12 <= f < b - 1e-12:
                    out.append(f'<geom type="sphere" pos="{(f - a) * l:.12g} 0 0" size="{r:g}" {gprops} '
                               f'rgba=".9 .4 .1 1" mass="0"/>')
        if obstacles:
            out.append(wall.link_capsule(ln, opt.wall_capsule_radius))
        return "".join(out)

    hinge = (f'type="hinge" axis="0 0 1" damping="{b_servo:g}" armature="0" '
             f'limited="false"')
    def pitch(i: int) -> str:
        """Out-of-plane compliance at joint i (a hinge about the link's
        horizontal normal), so that each link rests on the floor with its
        own weight instead of the ring resting as one rigid plate."""
        if opt.pitch_stiffness <= 0:
            return ""
        return (f'<joint name="p{i}" type="hinge" axis="0 1 0" stiffness="{opt.pitch_stiffness:g}" '
                f'damping="{opt.pitch_damping:g}" limited="false"/>')

    parts = []
    # The root is the second half of link 0 (from its midpoint to joint 1).
    if planar:
        root_joint = ('<joint name="root_x" type="slide" axis="1 0 0"/>'
                      '<joint name="root_y" type="slide" axis="0 1 0"/>'
                      '<joint name="root_rz" type="hinge" axis="0 0 1"/>')
        z0 = 0.0
    else:
        root_joint = '<freejoint name="root"/>'
        z0 = r
    parts.append(f'<body name="link0b" pos="{x0:.12g} {y0:.12g} {z0:g}">{root_joint}{piece(0.5, 1.0)}')
    for i in range(1, n):
        off = l / 2 if i == 1 else l
        parts.append(f'<body name="link{i}" pos="{off:.12g} 0 0">'
                     f'<joint name="j{i}" {hinge}/>{pitch(i)}{piece(0.0, 1.0)}')
    # The first half of link 0, carrying joint 0 at the end of link N-1,
    # is welded to link0b at the midpoint of link 0: the ring closure.
    parts.append(f'<body name="link0a" pos="{l:.12g} 0 0"><joint name="j0" {hinge}/>{pitch(0)}{piece(0.0, 0.5)}</body>')
    parts.append("</body>" * n)
    bodies = "\n".join(parts)

    acts = []
    for i in range(n):
        fl = f'forcelimited="true" forcerange="{-tl:g} {tl:g}"' if limited else 'forcelimited="false"'
        acts.append(f'<position name="servo{i}" joint="j{i}" kp="{kp:g}" {fl} '
                    f'ctrllimited="true" ctrlrange="{-lim:g} {lim:g}"/>')
    for i in range(n):
        # The emulator's one-sided joint-limit spring, as two one-sided
        # position actuators at +-joint_limit (always on, also when limp).
        acts.append(f'<position name="limhi{i}" joint="j{i}" kp="{klim:g}" forcelimited="true" '
                    f'forcerange="-1e6 0" ctrllimited="false"/>')
        acts.append(f'<position name="limlo{i}" joint="j{i}" kp="{klim:g}" forcelimited="true" '
                    f'forcerange="0 1e6" ctrllimited="false"/>')
    floor = "" if planar else (
        f'<geom name="floor" type="plane" size="5 5 0.1" contype="1" '
        f'conaffinity="{1 if opt.self_collision else 2}" condim="{condim}" friction="{fr}" '
        f'solref="{_fmt(opt.contact_solref)}" solimp="{_fmt(opt.contact_solimp)}" rgba=".8 .8 .8 1"/>')
    excl = (f'<exclude body1="link0a" body2="link{n - 1}"/><exclude body1="link0a" body2="link0b"/>'
            f'<exclude body1="link0b" body2="link1"/>')
    noslip = f' noslip_iterations="{opt.noslip_iterations}"' if opt.noslip_iterations > 0 else ""
    return f"""<mujoco model="loopy-ring">
  <compiler angle="radian" autolimits="false"/>
  <option timestep="{opt.timestep:g}" integrator="{opt.integrator}" cone="{opt.cone}"
          impratio="{opt.impratio:g}" jacobian="{opt.jacobian}" gravity="0 0 {-g:g}" iterations="100" tolerance="1e-8"{noslip}>
    <flag energy="disable"/>
  </option>
  <size memory="64M"/>
  <worldbody>
    {floor}
    {wall.obstacle_geoms(list(obstacles), opt)}
    {bodies}
  </worldbody>
  <contact>{excl}</contact>
  <equality>
    <weld name="closure" body1="link0a" body2="link0b" relpose="{l / 2:.12g} 0 0 1 0 0 0"
          solref="{_fmt(opt.closure_solref)}" solimp="{_fmt(opt.closure_solimp)}"/>
  </equality>
  <actuator>
    {chr(10).join(acts)}
  </actuator>
</mujoco>
"""


class Ring:
    """The compiled model plus the per-step work (viscous floor, limp servos)."""

    def __init__(self, body: dict, opt: ModelOptions, obstacles: tuple = ()):
        if mujoco is None:
            raise SystemExit("the mujoco package is missing: pip install -r requirements.txt")
        self.body = body
        self.opt = opt
        self.n = n = int(body["cells"])
        xml = build_mjcf(body, opt, obstacles)
        self.xml = xml
        self.m = mujoco.MjModel.from_xml_string(xml)
        self.d = mujoco.MjData(self.m)
        m = self.m
        bid = lambda name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        # The body whose origin is joint i (link0a for joint 0).
        self.link_ids = np.array([bid("link0a")] + [bid(f"link{i}") for i in range(1, n)])
        self.root_id = bid("link0b")
        self.jnt_qadr = np.array([m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"j{i}")] for i in range(n)])
        self.jnt_dadr = np.array([m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"j{i}")] for i in range(n)])
        self.servo_ids = np.arange(n)
        self.kp = float(body["stiffness_nm_per_rad"]) * opt.kp_scale
        self.b_servo = float(body["servo_damping_nms_per_rad"])
        self.lim = float(body["joint_limit_rad"])
        self.on = np.ones(n, dtype=bool)
        # Joint-limit actuators hold their set points for good.
        self.d.ctrl[n:3 * n:2] = self.lim
        self.d.ctrl[n + 1:3 * n:2] = -self.lim
        # The regular N-gon: every hinge at 2 pi / N (the model's qpos0 is
        # the straight chain; the weld is satisfied only once bent).
        self.d.qpos[self.jnt_qadr] = TAU / n
        self.d.ctrl[:n] = TAU / n
        mujoco.mj_forward(self.m, self.d)
        # Viscous floor: sample points on each link (local coordinates) and
        # their weights c l / K.
        self.viscous = body["friction"] == "viscous"
        self.explicit = self.viscous or opt.coulomb_model == "uniform"
        if opt.coulomb_model not in ("contacts", "uniform"):
            raise SystemExit(f"coulomb_model must be contacts or uniform, got {opt.coulomb_model!r}")
        l = float(body["link_length_m"])
        self.l = l
        fr = sample_fractions(int(body["friction_points_per_link"]))
        pb, loc = [], []
        for i in range(n):
            for f in fr:
                if i == 0:
                    b, x = (self.link_ids[0], f * l) if f < 0.5 else (self.root_id, (f - 0.5) * l)
                else:
                    b, x = self.link_ids[i], f * l
                pb.append(b)
                loc.append([x, 0.0, 0.0])
        self.samp_body = np.array(pb)                                        # (P,)
        self.samp_local = np.array(loc)                                      # (P, 3)
        self.samp_w = float(body["viscous_coeff_ns_per_m2"]) * l / len(fr)   # N s/m per point
        self.samp_f = float(body["coulomb_force_n"]) / len(fr)               # N per point
        self.rng = np.random.default_rng(opt.load_seed)
        self.load_factor = np.ones(len(pb))
        self.next_redraw = 0.0
        self._redraw()
        # The contacts with the obstacles, recorded after every substep.
        self.wall = None
        if obstacles:
            link_of_body = {int(b): i for i, b in enumerate(self.link_ids)}
            link_of_body[int(self.root_id)] = 0
            self.wall = wall.WallRecorder(m, n, link_of_body, list(obstacles), int(self.link_ids[0]))

    def _redraw(self):
        cv = self.opt.load_cv
        if cv > 0:
            k = 1.0 / (cv * cv)
            self.load_factor = self.rng.gamma(k, 1.0 / k, size=self.load_factor.shape)
        self.next_redraw += self.opt.load_redraw_s if self.opt.load_redraw_s > 0 else math.inf

    def set_enabled(self, on: np.ndarray):
        """Torque Enable per servo: a limp servo has no stiffness and no
        internal damping (as in the emulator)."""
        on = np.asarray(on, dtype=bool)
        if np.array_equal(on, self.on):
            return
        m = self.m
        for i in np.nonzero(on != self.on)[0]:
            kp = self.kp if on[i] else 0.0
            m.actuator_gainprm[i, 0] = kp
            m.actuator_biasprm[i, 1] = -kp
            m.dof_damping[self.jnt_dadr[i]] = self.b_servo if on[i] else 0.0
        self.on = on.copy()

    def _floor_forces(self):
        """The floor's force at every sample point, as applied forces
        (explicit): -c v (viscous) or -f v / max(|v|, eps) (uniform Coulomb)."""
        d = self.d
        pb = self.samp_body
        R = d.xmat[pb].reshape(-1, 3, 3)                          # (P, 3, 3)
        p = d.xpos[pb] + np.einsum("pij,pj->pi", R, self.samp_local)
        c = d.subtree_com[self.root_id]
        cv = d.cvel[pb]                                           # [rot, lin] at c
        vp = cv[:, 3:] + np.cross(cv[:, :3], p - c)
        vp[:, 2] = 0.0
        if self.viscous:
            f = -self.samp_w * vp
        else:
            sp = np.maximum(np.linalg.norm(vp, axis=1), self.opt.coulomb_eps)
            if d.time >= self.next_redraw:
                self._redraw()
            f = -(self.samp_f * self.load_factor / sp)[:, None] * vp
        tq = np.cross(p - d.xipos[pb], f)
        d.xfrc_applied[:] = 0.0
        np.add.at(d.xfrc_applied, (pb, slice(0, 3)), f)
        np.add.at(d.xfrc_applied, (pb, slice(3, 6)), tq)

    def advance(self, goals: np.ndarray, dt: float):
        """Hold `goals` for dt seconds (zero-order hold, as the servo's goal
        register between body steps)."""
        n = self.n
        self.d.ctrl[:n] = np.clip(goals, -self.lim, self.lim)
        k = max(1, int(round(dt / self.m.opt.timestep)))
        if self.explicit or self.wall:
            for _ in range(k):
                if self.explicit:
                    self._floor_forces()
                mujoco.mj_step(self.m, self.d)
                if self.wall:
                    self.wall.after_substep(self.d)
        else:
            mujoco.mj_step(self.m, self.d, nstep=k)
        return k

    def positions(self) -> np.ndarray:
        return self.d.xpos[self.link_ids, :2].copy()

    def thetas(self) -> np.ndarray:
        return self.d.qpos[self.jnt_qadr].copy()

    def cell_loads(self) -> np.ndarray | None:
        """Normal contact force on each cell's link divided by its weight
        (link 0's two halves together); None without contacts."""
        m, d = self.m, self.d
        if d.ncon == 0 or self.explicit:
            return None
        f6 = np.zeros(6)
        nf = np.zeros(m.nbody)
        for c in range(d.ncon):
            mujoco.mj_contactForce(m, d, c, f6)
            g1, g2 = d.contact.geom[c]
            b = m.geom_bodyid[g1] if m.geom_bodyid[g1] != 0 else m.geom_bodyid[g2]
            nf[b] += f6[0]
        cell = nf[self.link_ids].copy()
        cell[0] += nf[self.root_id]
        w = float(self.body["mass_per_cell_kg"]) * float(self.body["gravity_m_s2"])
        return cell / w

    def closure_gap(self) -> float:
        """Gap of the weld: the end of link0a against the origin of link0b (m)."""
        a = self.link_ids[0]
        end = self.d.xpos[a] + self.d.xmat[a].reshape(3, 3) @ np.array([self.l / 2, 0.0, 0.0])
        return float(np.linalg.norm(end - self.d.xpos[self.root_id]))


def read_goals(path: str):
    """goals.csv -> (t (R,), goals (R, N), on (R, N) bool)."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    if not header or header[0] != "t" or (len(header) - 1) % 2:
        raise SystemExit(f"{path}: not a goals header (t,goal0..,on0..)")
    n = (len(header) - 1) // 2
    want = ["t"] + [f"goal{i}" for i in range(n)] + [f"on{i}" for i in range(n)]
    if header != want:
        raise SystemExit(f"{path}: header must be t,goal0..goal{n - 1},on0..on{n - 1} in order")
    a = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if a.shape[1] != 1 + 2 * n:
        raise SystemExit(f"{path}: rows must have {1 + 2 * n} fields")
    t = a[:, 0]
    if len(t) == 0 or not np.all(np.diff(t) > 0) or t[0] <= 0:
        raise SystemExit(f"{path}: t must be positive and strictly increasing")
    return t, a[:, 1:1 + n], a[:, 1 + n:] != 0


def trace_header(n: int) -> str:
    return "t," + ",".join(f"x{i},y{i},theta{i}" for i in range(n))


class AtomicWriter:
    """Write to a temporary file beside `path`, rename over it on close."""

    def __init__(self, path: str):
        self.path = path
        d = os.path.dirname(os.path.abspath(path))
        fd, self.tmp = tempfile.mkstemp(prefix=".partial-", dir=d)
        self.f = os.fdopen(fd, "w", newline="\n")

    def write(self, s: str):
        self.f.write(s)

    def commit(self):
        self.f.flush()
        os.fsync(self.f.fileno())
        self.f.close()
        os.replace(self.tmp, self.path)

    def abort(self):
        self.f.close()
        try:
            os.unlink(self.tmp)
        except FileNotFoundError:
            pass


def write_json_atomic(path: str, obj):
    w = AtomicWriter(path)
    try:
        w.write(json.dumps(obj, indent=2, allow_nan=True) + "\n")
        w.commit()
    except BaseException:
        w.abort()
        raise


def replay(goals_path: str, body: dict, opt: ModelOptions, trace_path: str,
           trace_dt: float = 0.05, progress: bool = False, until: float | None = None,
           obstacles: tuple = ()) -> dict:
    """Replays goals_path through the ring and writes trace_path. With
    `obstacles` (wall.read_world) the ring meets them: the summary gets a
    `world` block, and the trace the emulator's contact columns after the
    cells (wall.sample_columns)."""
    t_rows, goals, on = read_goals(goals_path)
    n = goals.shape[1]
    if n != int(body["cells"]):
        raise SystemExit(f"goals.csv has {n} cells, body.json says {body['cells']}")
    if until is not None:
        keep = t_rows <= until + 1e-9
        t_rows, goals, on = t_rows[keep], goals[keep], on[keep]
    ring = Ring(body, opt, obstacles)
    w = AtomicWriter(trace_path)
    started = time.time()
    # Diagnostics over the second half of the schedule (README, "Replay summary").
    stats = {"closure_gap_max_m": 0.0, "closure_angle_max_rad": 0.0, "closure_angle_mean_rad": 0.0,
             "saturated_fraction": 0.0, "tracking_rms_rad": 0.0, "closure_offset_rad": 0.0,
             "max_penetration_m": 0.0}
    half = len(t_rows) // 2
    acc = {"sat": 0.0, "trk": 0.0, "off": 0.0, "ca": 0.0, "cnt": 0}
    loads = []
    tl = float(body["torque_limit_nm"])
    kp = ring.kp
    try:
        extra = "".join("," + c for c in wall.sample_columns(len(obstacles))) if ring.wall else ""
        w.write(trace_header(n) + extra + "\n")

        def emit(t):
            p = ring.positions()
            th = ring.thetas()
            row = np.empty((n, 3))
            row[:, :2] = p
            row[:, 2] = th
            contacts = ring.wall.sample_values() if ring.wall else ""
            w.write(f"{t:.6f}," + ",".join(f"{v:.7f}" for v in row.ravel()) + contacts + "\n")

        emit(0.0)
        next_trace = trace_dt
        prev_t = 0.0
        substeps = 0
        for k in range(len(t_rows)):
            ring.set_enabled(on[k])
            substeps += ring.advance(goals[k], t_rows[k] - prev_t)
            prev_t = t_rows[k]
            if ring.wall:
                ring.wall.end_step(ring.d, float(t_rows[k]))
            if t_rows[k] >= next_trace - 1e-9:
                emit(t_rows[k])
                next_trace += trace_dt
            if k >= half:
                th = ring.thetas()
                e = np.clip(goals[k], -ring.lim, ring.lim) - th
                en = ring.on
                if body["servo"] == "torque-limited":
                    acc["sat"] += float(np.mean((np.abs(kp * e) > tl) & en))
                acc["trk"] += float(np.sqrt(np.mean(e[en] ** 2))) if en.any() else 0.0
                acc["off"] += float(np.mean(goals[k] - th))
                acc["cnt"] += 1
                stats["closure_gap_max_m"] = max(stats["closure_gap_max_m"], ring.closure_gap())
                ca = abs(float(th.sum()) - TAU)
                stats["closure_angle_max_rad"] = max(stats["closure_angle_max_rad"], ca)
                acc["ca"] += ca
                if k % 50 == 0:
                    ld = ring.cell_loads()
                    if ld is not None:
                        loads.append(ld)
                if ring.d.ncon:
                    stats["max_penetration_m"] = max(stats["max_penetration_m"], float(-ring.d.contact.dist[:ring.d.ncon].min()))
            if progress and k % 6000 == 0:
                el = time.time() - started
                print(f"  t = {t_rows[k]:.0f} s of {t_rows[-1]:.0f} ({el:.0f} s wall)", file=sys.stderr)
            if not np.all(np.isfinite(ring.d.qpos)):
                raise SystemExit(f"simulation diverged at t = {t_rows[k]:.3f} s")
        w.commit()
    except BaseException:
        w.abort()
        raise
    c = max(acc["cnt"], 1)
    stats["saturated_fraction"] = acc["sat"] / c
    stats["tracking_rms_rad"] = acc["trk"] / c
    stats["closure_offset_rad"] = acc["off"] / c
    stats["closure_angle_mean_rad"] = acc["ca"] / c
    if loads:
        ld = np.array(loads)
        # How unevenly the contacts share the weight (1 = a cell's own weight).
        stats["cell_load_max"] = float(ld.max())
        stats["cell_load_cv"] = float(ld.std() / ld.mean())
        stats["cell_load_zero_fraction"] = float(np.mean(ld < 0.05))
    stats.update({
        "engine": "mujoco " + mujoco.__version__,
        "wall_s": time.time() - started,
        "robot_s": float(t_rows[-1]),
        "rows": int(len(t_rows)),
        "substeps": int(substeps),
        "body": body,
        "options": dataclasses.asdict(opt),
        "friction_coefficient_mu": float(body["coulomb_force_n"]) / (float(body["mass_per_cell_kg"]) * float(body["gravity_m_s2"])),
    })
    if ring.wall:
        stats["world"] = ring.wall.summary()
    return stats


def options_from_args(a) -> ModelOptions:
    o = ModelOptions()
    for f in dataclasses.fields(ModelOptions):
        v = getattr(a, f.name, None)
        if v is None:
            continue
        if isinstance(f.default, tuple):
            v = tuple(float(x) for x in v.split(","))
        setattr(o, f.name, v)
    return o


def add_option_args(p: argparse.ArgumentParser):
    g = p.add_argument_group("model options (defaults: ModelOptions in this file)")
    d = ModelOptions()
    for f in dataclasses.fields(ModelOptions):
        name = "--" + f.name.replace("_", "-")
        default = getattr(d, f.name)
        if isinstance(default, bool):
            g.add_argument(name, dest=f.name, type=lambda s: s.lower() in ("1", "true", "yes"),
                           help=f"true/false (default {default})")
        elif isinstance(default, tuple):
            g.add_argument(name, dest=f.name, help=f"comma list (default {','.join(map(str, default))})")
        else:
            g.add_argument(name, dest=f.name, type=type(default), help=f"(default {default})")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("replay", help="goals.csv + body.json -> trace.csv")
    r.add_argument("--goals", required=True)
    r.add_argument("--body", required=True)
    r.add_argument("--out", required=True, help="trace.csv to write")
    r.add_argument("--summary", help="replay summary JSON to write")
    r.add_argument("--trace-dt", type=float, default=0.05, help="seconds between trace rows (default 0.05)")
    r.add_argument("--until", type=float, help="stop after this robot time (s)")
    r.add_argument("--progress", action="store_true")
    r.add_argument("--world", help="world.toml: its fixed boxes and circles become MuJoCo geoms (wall.py); "
                   "or the world body.json carries")
    add_option_args(r)
    x = sub.add_parser("mjcf", help="print the MJCF model of body.json")
    x.add_argument("--body", required=True)
    x.add_argument("--world", help="world.toml: its fixed boxes and circles")
    add_option_args(x)
    a = ap.parse_args(argv)
    body = load_body(a.body)
    opt = options_from_args(a)
    obstacles = body_world(body, a.world)
    if a.cmd == "mjcf":
        print(Ring(body, opt, obstacles).xml if mujoco else build_mjcf(body, opt, obstacles))
        return
    s = replay(a.goals, body, opt, a.out, a.trace_dt, a.progress, a.until, obstacles)
    if a.summary:
        write_json_atomic(a.summary, s)
    print(json.dumps({k: s[k] for k in ("wall_s", "robot_s", "closure_gap_max_m", "closure_angle_max_rad", "saturated_fraction",
                                          "tracking_rms_rad", "closure_offset_rad", "max_penetration_m", "cell_load_cv",
                                          "world") if k in s}))


if __name__ == "__main__":
    main()
