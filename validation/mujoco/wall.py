"""The world's fixed obstacles in MuJoCo, and the contact record of a replay.

The emulator's links are segments from joint to joint and its obstacles are
parry shapes (ring-emulator/src/world/). Here each link carries a capsule of
radius `wall_capsule_radius` that collides with the obstacles and nothing
else (contype/conaffinity bit WALL_BIT), and each obstacle is a fixed geom
shrunk by that radius: the capsule's surface meets the shrunk shape where
the link's axis meets the real one, so gaps, penetrations and the moment of
contact are the emulator's (exact on faces; at a box's corner the Minkowski
sum is rounded by the radius). The floor keeps the emulator's law
(loopy_mujoco.py), so the wall is the only new physics.

MuJoCo's contacts act from dist < 0 (no margin; its `gap` does not keep a
contact within the margin out of the solver for these geoms: measured). The
emulator counts a link within 5 mm of an obstacle as a contact (with zero
force until it touches), so after each body step the recorder asks
mj_geomDistance for every link capsule within CONTACT_MARGIN of an obstacle.
Forces come from mj_contactForce after every substep.

  read_world(path)          world.toml -> [Obstacle] (boxes and circles)
  obstacle_geoms(obs, opt)  the MJCF of the obstacles
  WallRecorder              per substep: forces per link, penetration;
                            contact columns of the emulator's trace
  summarize_contacts(path) the contact figures of a trace in a world (either engine)
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass

import numpy as np

try:
    import mujoco
except ImportError:  # pragma: no cover - loopy_mujoco.py tells the user
    mujoco = None

# ring-emulator/src/body/world.rs CONTACT_MARGIN: a link this close to an
# obstacle is a contact (with zero force until it touches).
CONTACT_MARGIN = 0.005
# ring-emulator/src/world/file.rs DEFAULT_CONTACT_FRICTION.
DEFAULT_CONTACT_FRICTION = 0.3
# The contype/conaffinity bit of the link capsules and the obstacles (1 and
# 2 are the floor's, loopy_mujoco.py).
WALL_BIT = 4
# A trace row with a total normal force above this has a link
# pressing on an obstacle, N.
FORCE_THRESHOLD_N = 1e-3

OBSTACLE_KEYS = {"shape", "center", "radius", "size", "angle_deg", "points", "movable", "mass",
                 "friction", "contact_friction"}


@dataclass
class Obstacle:
    """A fixed obstacle: a box (center, size, angle) or a circle (center, radius)."""

    shape: str
    center: tuple
    size: tuple = (0.0, 0.0)
    radius: float = 0.0
    angle_deg: float = 0.0
    contact_friction: float = DEFAULT_CONTACT_FRICTION


def _number(v, key: str, lo: float, hi: float) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (lo <= v <= hi):
        raise SystemExit(f"world: `{key}`: {v!r} is not a number >= {lo:g} and <= {hi:g}")
    return float(v)


def _pair(v, key: str, lo: float, hi: float) -> tuple:
    if not isinstance(v, list) or len(v) != 2:
        raise SystemExit(f"world: `{key}`: {v!r} is not a pair [a, b]")
    return tuple(_number(x, f"{key}[{i}]", lo, hi) for i, x in enumerate(v))


def parse_world(text: str) -> list[Obstacle]:
    """The fixed boxes and circles of a world file's text. What the MuJoCo
    replay cannot reproduce is refused by name: polygons, movable obstacles,
    patches and slopes (a light is accepted: it acts only through the
    chemistry, whose goals the replay takes as given)."""
    try:
        w = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SystemExit(f"world: not TOML: {e}")
    for key in w:
        if key in ("patch", "slope"):
            raise SystemExit(f"world: `{key}`: the MuJoCo replay has no {key}s (fixed boxes and circles only)")
        if key not in ("obstacle", "light"):
            raise SystemExit(f"world: unknown table `{key}`")
    out = []
    for i, t in enumerate(w.get("obstacle", [])):
        name = f"obstacle[{i}]"
        unknown = set(t) - OBSTACLE_KEYS
        if unknown:
            raise SystemExit(f"world: `{name}`: unknown keys {sorted(unknown)}")
        if t.get("movable", False):
            raise SystemExit(f"world: `{name}.movable`: the MuJoCo replay has fixed obstacles only")
        shape = t.get("shape")
        if shape not in ("box", "circle"):
            raise SystemExit(f"world: `{name}.shape`: {shape!r}; the MuJoCo replay has \"box\" and \"circle\"")
        if "center" not in t:
            raise SystemExit(f"world: `{name}`: a {shape} needs `center`")
        o = Obstacle(shape=shape, center=_pair(t["center"], f"{name}.center", -1000.0, 1000.0),
                     contact_friction=_number(t.get("contact_friction", DEFAULT_CONTACT_FRICTION),
                                              f"{name}.contact_friction", 0.0, 10.0))
        if shape == "box":
            if "size" not in t:
                raise SystemExit(f"world: `{name}`: a box needs `size`")
            o.size = _pair(t["size"], f"{name}.size", 1e-9, 1000.0)
            o.angle_deg = _number(t.get("angle_deg", 0.0), f"{name}.angle_deg", -360.0, 360.0)
        else:
            if "radius" not in t:
                raise SystemExit(f"world: `{name}`: a circle needs `radius`")
            o.radius = _number(t["radius"], f"{name}.radius", 1e-9, 1000.0)
        out.append(o)
    return out


def read_world(path: str) -> list[Obstacle]:
    with open(path) as f:
        text = f.read()
    try:
        return parse_world(text)
    except SystemExit as e:
        raise SystemExit(f"{path}: {e}".replace(f"{path}: world: ", f"{path}: "))


def link_capsule(length: float, radius: float) -> str:
    """The MJCF geom of a link's part from its body origin to `length` that
    meets the obstacles (massless; the link's inertia is set apart). Its
    friction is 0: MuJoCo takes the larger of the two geoms', so the
    obstacle's contact_friction holds (MuJoCo's default 1 would win)."""
    return (f'<geom type="capsule" fromto="0 0 0 {length:.12g} 0 0" size="{radius:g}" contype="{WALL_BIT}" '
            f'conaffinity="0" condim="3" friction="0 0 0" group="3" rgba=".2 .8 .2 .3" mass="0"/>')


def obstacle_geoms(obstacles: list[Obstacle], opt) -> str:
    """The fixed geoms of the obstacles, each shrunk by the link capsule's
    radius."""
    r = opt.wall_capsule_radius
    sr = " ".join(f"{x:g}" for x in opt.wall_solref)
    si = " ".join(f"{x:g}" for x in opt.wall_solimp)
    out = []
    for i, o in enumerate(obstacles):
        props = (f'contype="0" conaffinity="{WALL_BIT}" condim="3" friction="{o.contact_friction:g} 0 0" '
                 f'solref="{sr}" solimp="{si}" '
                 f'rgba=".6 .4 .3 1"')
        x, y = o.center
        if o.shape == "box":
            hx, hy = o.size[0] / 2 - r, o.size[1] / 2 - r
            if hx <= 0 or hy <= 0:
                raise SystemExit(f"obstacle[{i}]: a box thinner than twice the capsule radius {r:g} m")
            a = math.radians(o.angle_deg)
            out.append(f'<geom name="obstacle{i}" type="box" pos="{x:.12g} {y:.12g} 0" size="{hx:.12g} {hy:.12g} 0.1" '
                       f'euler="0 0 {a:.12g}" {props}/>')
        else:
            if o.radius <= r:
                raise SystemExit(f"obstacle[{i}]: a circle no larger than the capsule radius {r:g} m")
            out.append(f'<geom name="obstacle{i}" type="cylinder" pos="{x:.12g} {y:.12g} 0" '
                       f'size="{o.radius - r:.12g} 0.1" {props}/>')
    return "\n    ".join(out)


# The trace's first sample columns in a world, after the cells
# (ring-emulator/src/world/record.rs, SAMPLE_COLUMNS).
SAMPLE_COLUMNS = ["contacts", "normal_force_n", "tangent_force_n", "peak_force_n", "penetration_m"]


def sample_columns(k: int) -> list[str]:
    """The columns a trace carries after its cells in a world of k obstacles."""
    return SAMPLE_COLUMNS + [f"obstacle{i}_{q}" for i in range(k) for q in ("x", "y", "turn")]


def read_contacts(path: str) -> np.ndarray:
    """The rows of a trace.csv's contact columns (either engine): t, then
    SAMPLE_COLUMNS, by name."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    want = ["t"] + SAMPLE_COLUMNS
    if not set(want) <= set(header):
        raise SystemExit(f"{path}: no contact columns in its trace header ({','.join(SAMPLE_COLUMNS)})")
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, usecols=[header.index(c) for c in want])


class WallRecorder:
    """The contacts between the links and the obstacles after each substep.

    A link may touch a box at two points (MuJoCo's capsule-box contact);
    the emulator has one contact per link and obstacle, a contact at a
    link's far end being the next link's, so forces are assigned so and
    summed per link and obstacle: its normal and tangential parts (normal
    from the obstacle towards the link, tangent = the normal turned by +90
    degrees, as the emulator's) and its size. `link_of_body` maps each
    body to its link; `mid_link_body` is the body whose capsule ends
    mid-link (link 0's first half).
    """

    def __init__(self, m, cells: int, link_of_body: dict, obstacles: list[Obstacle], mid_link_body: int):
        self.m = m
        self.k = len(obstacles)
        self.obstacles = obstacles
        self.geom_obstacle = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"obstacle{i}"): i
                              for i in range(self.k)}
        self.link_of_body = link_of_body
        self.cells = cells
        # Each link capsule: its geom, link, body, and whether its far end
        # is the link's (not for link 0's first half, which ends mid-link).
        self.capsules = []
        for g in range(m.ngeom):
            if m.geom_contype[g] != WALL_BIT:
                continue
            b = int(m.geom_bodyid[g])
            self.capsules.append((g, link_of_body[b], b, 2.0 * float(m.geom_size[g][1]), b != mid_link_body))
        self.capsule_of_geom = {c[0]: c for c in self.capsules}
        self.fromto = np.zeros(6)
        self.f6 = np.zeros(6)
        # The links within CONTACT_MARGIN of an obstacle after the last body
        # step, and the last substep's forces per (link, obstacle).
        self.near = set()
        self.normal = {}
        self.tangent = {}
        self.depth = 0.0
        # Over the run.
        self.first_contact_s = None
        self.first_force_s = None
        self.contact_steps = 0
        self.links = set()
        self.pressed = set()
        self.peak_force_n = 0.0
        self.peak_total_force_n = 0.0
        self.max_penetration_m = 0.0
        self.max_contacts = 0

    def observe(self, d):
        """After a substep: its contact forces per link and obstacle."""
        self.normal.clear()
        self.tangent.clear()
        self.depth = 0.0
        vec = {}
        for c in range(d.ncon):
            con = d.contact[c]
            g1, g2 = int(con.geom[0]), int(con.geom[1])
            if g1 in self.geom_obstacle:
                o, g, sign = self.geom_obstacle[g1], g2, 1.0
            elif g2 in self.geom_obstacle:
                o, g, sign = self.geom_obstacle[g2], g1, -1.0
            else:
                continue
            _, link, b, length, ends_link = self.capsule_of_geom[g]
            # A contact at a link's far end (the joint it shares with the
            # next link: a lobe's tip pressing on the wall) is the next
            # link's, as the emulator counts it; both capsules touch there
            # and MuJoCo splits the force between them.
            if ends_link and (np.asarray(con.pos) - d.xpos[b]) @ d.xmat[b].reshape(3, 3)[:, 0] >= length * (1.0 - 1e-6):
                link = (link + 1) % self.cells
            key = (link, o)
            self.depth = max(self.depth, -float(con.dist))
            mujoco.mj_contactForce(self.m, d, c, self.f6)
            frame = np.asarray(con.frame).reshape(3, 3)
            # The force geom1 exerts on geom2, in the world; the link's is
            # that when it is geom2 (sign = 1), its opposite otherwise.
            f = sign * (frame.T @ self.f6[:3])
            n = sign * frame[0]
            prev = vec.get(key)
            vec[key] = (f if prev is None else prev[0] + f, n)
        for key, (f, n) in vec.items():
            nrm = n[:2] / max(np.linalg.norm(n[:2]), 1e-300)
            self.normal[key] = float(f[:2] @ nrm)
            self.tangent[key] = float(f[:2] @ np.array([-nrm[1], nrm[0]]))
        return self

    def end_step(self, d, t: float):
        """After a body step ending at t (the emulator's WorldRecorder::observe)."""
        self.near.clear()
        for g_obs, o in self.geom_obstacle.items():
            for g, link, b, length, ends_link in self.capsules:
                if mujoco.mj_geomDistance(self.m, d, g, g_obs, CONTACT_MARGIN, self.fromto) >= CONTACT_MARGIN:
                    continue
                # As the emulator: a contact at a link's far end is the next
                # link's, at its start (unless the link lies parallel to
                # the face, when its far end is only one of its nearest
                # points).
                axis = d.xmat[b].reshape(3, 3)[:, 0]
                along = (self.fromto[:3] - d.xpos[b]) @ axis
                gap = self.fromto[3:] - self.fromto[:3]
                tilt = abs(gap @ axis) / max(float(np.linalg.norm(gap)), 1e-300)
                if ends_link and along >= length * (1.0 - 1e-6) and tilt > 1e-6:
                    continue
                self.near.add((link, o))
        self.near.update(self.normal)
        if self.near:
            self.contact_steps += 1
            if self.first_contact_s is None:
                self.first_contact_s = t
            self.links.update(link for link, _ in self.near)
            self.max_contacts = max(self.max_contacts, len(self.near))
        total = sum(self.normal.values())
        if total > FORCE_THRESHOLD_N and self.first_force_s is None:
            self.first_force_s = t
        self.pressed.update(link for (link, _), v in self.normal.items() if v > FORCE_THRESHOLD_N)

    def after_substep(self, d):
        self.observe(d)
        for key, fn in self.normal.items():
            self.peak_force_n = max(self.peak_force_n, math.hypot(fn, self.tangent[key]))
        self.peak_total_force_n = max(self.peak_total_force_n, sum(self.normal.values()))
        self.max_penetration_m = max(self.max_penetration_m, self.depth)

    def sample_values(self) -> str:
        """The trace row's sample columns (sample_columns), from the last
        substep's contacts, with a leading comma."""
        peak = max((math.hypot(self.normal[k], self.tangent[k]) for k in self.normal), default=0.0)
        row = [str(len(self.near)), f"{sum(self.normal.values()):.9g}",
               f"{sum(self.tangent.values()):.9g}", f"{peak:.9g}", f"{self.depth:.9g}"]
        for o in self.obstacles:
            row += [f"{o.center[0]:g}", f"{o.center[1]:g}", f"{math.radians(o.angle_deg):g}"]
        return "," + ",".join(row)

    def summary(self) -> dict:
        """The replay's `world` block, in the emulator's names where they exist."""
        return {
            "obstacles": self.k,
            "first_contact_s": self.first_contact_s,
            "first_force_s": self.first_force_s,
            "contact_steps": self.contact_steps,
            "max_contacts": self.max_contacts,
            "links": sorted(self.links),
            "links_pressed": sorted(self.pressed),
            "peak_force_n": self.peak_force_n,
            "peak_total_force_n": self.peak_total_force_n,
            "max_penetration_m": self.max_penetration_m,
        }


def summarize_contacts(path: str, until: float | None = None) -> dict:
    """The contact figures of a trace.csv in a world, the emulator's or the replay's
    (one definition for both), over its rows up to `until`: the first row
    with a link within the contact margin, the first with a normal force
    above FORCE_THRESHOLD_N, rows in contact, the largest force at one
    contact (one link), the largest total normal force, the deepest
    penetration, and the normal impulse (the integral of the total normal
    force over time, rows as steps: what pushes the ring away)."""
    a = read_contacts(path)
    if until is not None:
        a = a[a[:, 0] <= until + 1e-9]
    t, contacts, normal, peak, pen = a[:, 0], a[:, 1], a[:, 2], a[:, 4], a[:, 5]
    pressed = normal > FORCE_THRESHOLD_N
    first = lambda mask: float(t[np.argmax(mask)]) if mask.any() else None
    return {
        "rows": int(len(t)),
        "first_contact_s": first(contacts > 0),
        "first_force_s": first(normal > FORCE_THRESHOLD_N),
        "contact_rows": int(np.sum(contacts > 0)),
        "pressed_rows": int(np.sum(pressed)),
        "peak_force_n": float(peak.max()) if len(t) else 0.0,
        "peak_total_force_n": float(normal.max()) if len(t) else 0.0,
        "max_penetration_m": float(pen.max()) if len(t) else 0.0,
        "mean_total_force_n": float(normal[pressed].mean()) if pressed.any() else 0.0,
        "normal_impulse_n_s": float(np.sum(normal * np.diff(t, prepend=0.0))),
    }


def contact_episodes(path: str) -> list[dict]:
    """The spells of a trace.csv in a world with a link within the contact
    margin: start and end (s), rows with a force, the peak total normal
    force (N) and the normal impulse (N s) of each."""
    a = read_contacts(path)
    if not len(a):
        return []
    t, near, normal = a[:, 0], a[:, 1] > 0, a[:, 2]
    dt = np.diff(t, prepend=0.0)
    idx = np.nonzero(near)[0]
    out = []
    for run in np.split(idx, np.nonzero(np.diff(idx) > 1)[0] + 1) if len(idx) else []:
        out.append({"start_s": float(t[run[0]]), "end_s": float(t[run[-1]]),
                    "pressed_rows": int(np.sum(normal[run] > FORCE_THRESHOLD_N)),
                    "peak_total_force_n": float(normal[run].max()),
                    "normal_impulse_n_s": float(np.sum(normal[run] * dt[run]))})
    return out
