"""The loopy module against the loopy command line: the same numbers to the
bit, the same error messages, the GIL released while a ring runs."""

import json
import os
import re
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import loopy

REPO = Path(__file__).resolve().parents[2]
# Wall-clock figures: the only ones two runs of the same arguments differ in.
WALL_CLOCK = {"real_time_factor"}


@pytest.fixture(scope="session")
def cli() -> Path:
    """The `loopy` binary (LOOPY_BIN, else the repository's debug build)."""
    path = Path(os.environ.get("LOOPY_BIN", REPO / "target" / "debug" / "loopy"))
    if not path.is_file():
        pytest.fail(f"{path} is missing: cargo build -p ring-emulator --bin loopy")
    return path


def cli_run(cli: Path, out: Path, *args: str) -> tuple:
    """`loopy run ARGS --out OUT`: its summary.json and trace.csv (a dict
    of the header's names to columns)."""
    subprocess.run([str(cli), "run", *args, "--out", str(out)], check=True, capture_output=True)
    summary = json.loads((out / "summary.json").read_text())
    path = out / "trace.csv"
    names = path.read_text().split("\n", 1)[0].split(",")
    values = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return summary, dict(zip(names, values.T))


def cli_error(cli: Path, *args: str) -> str:
    """The message `loopy ARGS` fails with (exit code 2), after `error: `."""
    p = subprocess.run([str(cli), *args], capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    text = p.stderr.split("error: ", 1)[1]
    return text.split("\n\n")[0].rstrip()


def bits(a: np.ndarray) -> np.ndarray:
    """The bit patterns of float64 values (so -0.0 != 0.0 and NaN == NaN)."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def same_summary(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    differ = {k for k in a if a[k] != b[k]}
    assert differ <= WALL_CLOCK, {k: (a[k], b[k]) for k in differ - WALL_CLOCK}


def same_trace(result: "loopy.RunResult", trace: dict) -> None:
    cells = sum(1 for name in trace if re.fullmatch(r"x\d+", name))
    assert result.x.shape == (len(trace["t"]), cells)
    assert np.array_equal(bits(result.t), bits(trace["t"]))
    for q in ("x", "y", "theta"):
        column = np.stack([trace[f"{q}{i}"] for i in range(cells)], axis=1)
        assert np.array_equal(bits(getattr(result, q)), bits(column)), q
    # A world's columns after the cells, by name.
    after = list(trace)[1 + 3 * cells:]
    assert list(result.contacts) == after
    for name in after:
        assert np.array_equal(bits(result.contacts[name]), bits(trace[name])), name


RUNS = [
    (dict(seconds=20), ["--seconds", "20", "--mode", "fast"]),
    (
        dict(cells=12, seconds=4, seed=7, params={"beta": 300, "v": 0.5}, friction="coulomb"),
        ["--cells", "12", "--seconds", "4", "--mode", "fast", "--seed", "7",
         "--param", "beta=300", "--param", "v=0.5", "--friction", "coulomb"],
    ),
    (
        dict(cells=12, seconds=3, mode="fidelity", fail=[2], faults=["reboot:3@1", "cut:4@1+0.5"],
             trace_every=0.1, drop_rate=0.001),
        ["--cells", "12", "--seconds", "3", "--mode", "fidelity", "--fail", "2",
         "--fault", "reboot:3@1", "--fault", "cut:4@1+0.5", "--trace-every", "0.1",
         "--drop-rate", "0.001"],
    ),
]


@pytest.mark.parametrize("kwargs,args", RUNS)
def test_run_equals_the_cli_to_the_bit(cli, tmp_path, kwargs, args):
    summary, trace = cli_run(cli, tmp_path / "cli", *args)
    r = loopy.run(**kwargs)
    same_summary(r.summary, summary)
    same_trace(r, trace)


def test_run_writes_the_cli_files_when_asked(cli, tmp_path):
    r = loopy.run(cells=12, seconds=2, out=tmp_path / "py")
    written = json.loads((tmp_path / "py" / "summary.json").read_text())
    same_summary(written, r.summary)
    assert (tmp_path / "py" / "trace.csv").is_file()
    summary, trace = cli_run(cli, tmp_path / "cli", "--cells", "12", "--seconds", "2", "--mode", "fast")
    same_summary(r.summary, summary)
    same_trace(r, trace)


def test_morphogens_come_when_asked():
    r = loopy.run(cells=12, seconds=2)
    assert r.activator is None and r.inhibitor is None and r.morphogen is None
    m = loopy.run(cells=12, seconds=2, morphogens=True)
    for a in (m.activator, m.inhibitor, m.morphogen):
        assert a.shape == m.x.shape and a.dtype == np.float64 and np.isfinite(a).all()
    assert np.array_equal(m.x, r.x)
    ring = loopy.Ring(cells=12)
    ring.step(int(round(2 / ring.dt)))
    assert np.array_equal(m.activator[-1], ring.state["activator"])


@pytest.mark.parametrize("mode", ["fast", "fidelity"])
def test_ring_stepping_equals_run(mode):
    seconds = 2.0
    kwargs = dict(cells=12, mode=mode, seed=3, params={"beta": 250})
    r = loopy.run(seconds=seconds, **kwargs)
    ring = loopy.Ring(**kwargs)
    every = int(round((r.t[1] - r.t[0]) / ring.dt))
    rows = [ring.positions]
    angles = [ring.state["angles"]]
    for _ in range(len(r.t) - 1):
        ring.step(every)
        rows.append(ring.positions)
        angles.append(ring.state["angles"])
    rows = np.array(rows)
    assert ring.time == pytest.approx(seconds)
    assert np.array_equal(bits(rows[:, :, 0]), bits(r.x))
    assert np.array_equal(bits(rows[:, :, 1]), bits(r.y))
    assert np.array_equal(bits(np.array(angles)), bits(r.theta))
    same_summary(ring.summary(), r.summary)


def test_ring_state_is_a_copy_and_live_changes_act():
    ring = loopy.Ring(cells=12)
    s = ring.state
    assert set(s) == {"activator", "inhibitor", "morphogen", "angles"}
    assert all(v.shape == (12,) for v in s.values())
    p = ring.positions
    assert p.shape == (12, 2)
    p[:] = 0.0
    assert not np.array_equal(ring.positions, p)
    ring.step(500)
    plain = loopy.Ring(cells=12)
    plain.step(500)
    ring.set_params(beta=300)
    ring.fail(4)
    ring.step(500)
    plain.step(500)
    assert not np.array_equal(ring.state["activator"], plain.state["activator"])
    assert ring.summary()["params"]["beta"] == 300


def test_ring_inject_acts_as_the_fault_flag():
    kwargs = dict(cells=12, mode="fidelity")
    scheduled = loopy.Ring(faults=["reboot:3@0.5"], **kwargs)
    injected = loopy.Ring(**kwargs)
    injected.inject("reboot:3@0.5")
    plain = loopy.Ring(**kwargs)
    for r in (scheduled, injected, plain):
        r.step(1000)
    assert np.array_equal(scheduled.state["activator"], injected.state["activator"])
    assert not np.array_equal(plain.state["activator"], injected.state["activator"])


ERRORS = [
    (dict(cells=2), ["--cells", "2"], ValueError),
    (dict(cells=16_777_216), ["--cells", "16777216"], ValueError),
    (dict(seconds=0), ["--seconds", "0"], ValueError),
    (dict(seconds=1e6), ["--seconds", "1000000"], ValueError),
    (dict(params={"beta": -1}), ["--param", "beta=-1"], ValueError),
    (dict(params={"nope": 1}), ["--param", "nope=1"], ValueError),
    (dict(mode="slow"), ["--mode", "slow"], ValueError),
    (dict(fail=[40]), ["--fail", "40"], ValueError),
    (dict(faults=["reboot:3@5"], seconds=10), ["--fault", "reboot:3@5", "--seconds", "10"], ValueError),
    (dict(drop_rate=2), ["--drop-rate", "2"], ValueError),
    (dict(preset="none"), ["--preset", "none"], ValueError),
    (dict(faults_file="/nonexistent/faults.txt"), ["--faults", "/nonexistent/faults.txt"], OSError),
]


@pytest.mark.parametrize("kwargs,args,error", ERRORS)
def test_errors_have_the_cli_wording(cli, tmp_path, kwargs, args, error):
    mode = [] if "--mode" in args else ["--mode", "fast"]
    message = cli_error(cli, "run", *mode, *args, "--out", str(tmp_path / "o"))
    with pytest.raises(error) as e:
        loopy.run(**{"mode": "fast", **kwargs})
    assert str(e.value) == message


def test_ring_errors_have_the_cli_wording(cli):
    with pytest.raises(ValueError) as e:
        loopy.Ring(cells=2)
    assert str(e.value) == cli_error(cli, "run", "--cells", "2")
    ring = loopy.Ring(cells=12)
    with pytest.raises(ValueError, match="beta must be a finite number > 0"):
        ring.set_params(beta=-1)
    with pytest.raises(ValueError, match="12 cells"):
        ring.fail(12)
    with pytest.raises(ValueError, match="need --mode fidelity"):
        ring.inject("reboot:3@1")
    with pytest.raises(ValueError, match="is not a cell or link number"):
        loopy.Ring(cells=12, mode="fidelity").inject("reboot:x@1")


@pytest.mark.parametrize(
    "kwargs",
    [dict(cells="36"), dict(cells=36.0), dict(cells=True), dict(seconds="60"), dict(params=[1]),
     dict(params={"beta": "300"}), dict(fail=3), dict(fail=["3"]), dict(faults="reboot:1@1"),
     dict(mode=1), dict(out=3)],
)
def test_wrong_types_are_type_errors(kwargs):
    with pytest.raises(TypeError, match="invalid value .* expected"):
        loopy.run(**kwargs)


def test_the_gil_is_released_while_a_ring_runs():
    done = {}

    def work():
        done["result"] = loopy.run(seconds=60)

    thread = threading.Thread(target=work)
    started = time.perf_counter()
    thread.start()
    count = 0
    while thread.is_alive():
        count += 1
    thread.join()
    elapsed = time.perf_counter() - started
    # With the GIL held for the whole run this thread would count almost
    # nothing; released, it spins freely the whole time.
    assert elapsed > 0.05
    assert count > 10_000, (count, elapsed)
    assert done["result"].t.shape[0] > 0


def test_the_gil_is_released_while_a_ring_steps():
    ring = loopy.Ring(cells=36)
    thread = threading.Thread(target=lambda: ring.step(300_000))
    started = time.perf_counter()
    thread.start()
    count = 0
    while thread.is_alive():
        count += 1
    thread.join()
    elapsed = time.perf_counter() - started
    assert elapsed > 0.05
    assert count > 10_000, (count, elapsed)
    assert ring.ticks == 300_000


def _ctrl_c_in(seconds):
    """Sends this process SIGINT, as Ctrl-C does, after `seconds`."""
    timer = threading.Timer(seconds, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    return timer


@pytest.fixture
def ctrl_c_raises():
    """Python's own SIGINT handler for the test: a shell starts a
    background job with SIGINT ignored, and Python then installs none."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


@pytest.mark.usefixtures("ctrl_c_raises")
def test_ctrl_c_stops_a_long_run_and_writes_nothing(tmp_path):
    timer = _ctrl_c_in(0.5)
    started = time.perf_counter()
    # 100000 s of robot time: minutes of work, unless stopped.
    with pytest.raises(KeyboardInterrupt):
        loopy.run(seconds=100_000, trace_every=100, out=tmp_path / "out")
    timer.join()
    assert time.perf_counter() - started < 60
    assert list(tmp_path.iterdir()) == []


@pytest.mark.usefixtures("ctrl_c_raises")
def test_ctrl_c_stops_a_long_step_and_the_ring_steps_on():
    ring = loopy.Ring(cells=36)
    ticks = 9_000_000
    timer = _ctrl_c_in(0.5)
    with pytest.raises(KeyboardInterrupt):
        ring.step(ticks)
    timer.join()
    reached = ring.ticks
    assert 0 < reached < ticks
    ring.step(3)
    assert ring.ticks == reached + 3


def test_an_unknown_keyword_is_a_type_error():
    with pytest.raises(TypeError, match=r"run\(\) got an unexpected keyword argument 'cell'"):
        loopy.run(cell=12)
    with pytest.raises(TypeError, match=r"Ring\(\) got an unexpected keyword argument 'out'"):
        loopy.Ring(out="x")


WALL = """
[[obstacle]]
shape = "box"
center = [0.7, 0.0]
size = [0.2, 1.0]
"""


@pytest.mark.parametrize("block", ["faults", "world"])
def test_ring_summary_has_the_runs_fault_and_world_blocks(tmp_path, block):
    if block == "faults":
        kwargs = dict(cells=12, mode="fidelity", faults=["reboot:3@0.5", "silent:5@1+0.5"])
    else:
        world = tmp_path / "wall.toml"
        world.write_text(WALL)
        kwargs = dict(cells=36, world=world)
    seconds = 3.0
    r = loopy.run(seconds=seconds, **kwargs)
    ring = loopy.Ring(**kwargs)
    ring.step(int(round(seconds / ring.dt)))
    assert r.summary[block]
    same_summary(ring.summary(), r.summary)


def test_a_world_run_equals_the_cli_to_the_bit(cli, tmp_path):
    world = tmp_path / "wall.toml"
    world.write_text(WALL)
    summary, trace = cli_run(
        cli, tmp_path / "cli", "--seconds", "20", "--mode", "fast", "--world", str(world))
    r = loopy.run(seconds=20, world=world)
    same_summary(r.summary, summary)
    same_trace(r, trace)
    assert "world" in r.summary
    assert list(r.contacts)[:5] == ["contacts", "normal_force_n", "tangent_force_n", "peak_force_n",
                                    "penetration_m"]
    assert r.contacts["obstacle0_x"].shape == r.t.shape and r.contacts["penetration_m"].max() <= 1e-3
    ring = loopy.Ring(world=str(world))
    ring.step(int(round(20 / ring.dt)))
    assert np.array_equal(bits(ring.positions[:, 0]), bits(r.x[-1]))


def test_a_bad_world_file_is_a_value_error_with_its_line(cli, tmp_path):
    world = tmp_path / "bad.toml"
    world.write_text(WALL.replace("size = [0.2, 1.0]", "size = [0.2, -1.0]"))
    message = cli_error(cli, "run", "--mode", "fast", "--world", str(world), "--out", str(tmp_path / "o"))
    with pytest.raises(ValueError) as e:
        loopy.run(seconds=1, world=world)
    assert str(e.value) == message
    assert ":5:" in message


def test_rings_in_threads_give_the_sequential_results():
    from concurrent.futures import ThreadPoolExecutor

    seeds = [1, 2, 3]
    with ThreadPoolExecutor(3) as pool:
        parallel = list(pool.map(lambda s: loopy.run(cells=12, seconds=3, seed=s), seeds))
    for s, r in zip(seeds, parallel):
        alone = loopy.run(cells=12, seconds=3, seed=s)
        assert np.array_equal(bits(r.x), bits(alone.x))
        same_summary(r.summary, alone.summary)


def test_analyze_on_a_trace_equals_the_cli_and_the_run(cli, tmp_path):
    summary, _ = cli_run(cli, tmp_path / "run", "--cells", "12", "--seconds", "6", "--mode", "fast")
    trace = tmp_path / "run" / "trace.csv"
    subprocess.run([str(cli), "analyze", str(trace), "--param", "v=1", "--param", "s=1",
                    "--json", str(tmp_path / "a.json")], check=True, capture_output=True)
    expected = json.loads((tmp_path / "a.json").read_text())
    got = loopy.analyze(trace, params={"v": 1, "s": 1})
    assert got == expected
    # The trace holds every sample the run's summary was made from.
    for key in ("omega_mc", "omega_me", "omega_ce", "lobes"):
        assert got["summary"][key] == summary[key]
    with pytest.raises(ValueError) as e:
        loopy.analyze(trace, from_=-1)
    assert str(e.value) == cli_error(cli, "analyze", str(trace), "--from", "-1")
    with pytest.raises(OSError):
        loopy.analyze(tmp_path / "missing.csv")


def test_dispersion_equals_the_cli(cli):
    d = loopy.dispersion(cells=36, params={"beta": 300})
    out = subprocess.run([str(cli), "dispersion", "--param", "beta=300"], check=True,
                         capture_output=True, text=True).stdout.splitlines()
    rows = [line.split() for line in out[2:] if line.strip() and line.split()[0].isdigit()]
    assert len(rows) == len(d["k"]) == len(d["growth"])
    for (k, g, *_), dk, dg in zip(rows, d["k"], d["growth"]):
        assert int(k) == dk and float(g) == round(dg, 5)
    last = out[-1]
    if d["lobes"] is None:
        assert last.startswith("no unstable mode")
    else:
        assert last == f"unstable band: k = {d['band'][0]}..{d['band'][1]}; predicted lobes: {d['lobes']}"
    assert set(loopy.presets()) >= {"paper", "calibrated-3-lobes"}
