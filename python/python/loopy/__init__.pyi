"""Loopy from Python: run the ring of servo cells, step it, measure motion.

Every keyword maps to the ``loopy`` command line's flag of the same name
(``bit_flip_rate`` is ``--bit-flip-rate``) and is checked by the CLI's own
parsers: a value out of its bound raises ``ValueError`` with the CLI's
message, a value of the wrong Python type ``TypeError``, a file that cannot
be read or written ``OSError``.
"""

import os
from typing import Dict, List, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

PathLike = Union[str, "os.PathLike[str]"]
Number = Union[int, float]
FloatArray = npt.NDArray[np.float64]

class RunResult:
    """A finished run: the summary and every trace row as numpy arrays.

    The arrays are the rows ``trace.csv`` holds (the initial pose at t = 0,
    then one row every ``trace_every`` seconds), ``rows x cells``, float64.
    """

    summary: Dict[str, object]
    """The dict ``summary.json`` holds (parsed from the same JSON text)."""
    summary_json: str
    """``summary.json``'s text, as the CLI writes it."""
    t: FloatArray
    """Robot time of each row, s (shape ``(rows,)``)."""
    x: FloatArray
    """World x of each cell, m (``(rows, cells)``)."""
    y: FloatArray
    """World y of each cell, m (``(rows, cells)``)."""
    theta: FloatArray
    """Joint (exterior turning) angle of each cell, rad (``(rows, cells)``)."""
    activator: Optional[FloatArray]
    """q_act per row and cell; None unless ``morphogens=True``."""
    inhibitor: Optional[FloatArray]
    """q_inh per row and cell; None unless ``morphogens=True``."""
    morphogen: Optional[FloatArray]
    """q_pas (the passive morphogen) per row and cell; None unless ``morphogens=True``."""
    contacts: Dict[str, FloatArray]
    """A world's columns of ``trace.csv`` after the cells, by name, each of
    shape ``(rows,)``: ``contacts``, ``normal_force_n``, ``tangent_force_n``,
    ``peak_force_n``, ``penetration_m``, then ``obstacleI_x``,
    ``obstacleI_y``, ``obstacleI_turn`` per obstacle. Empty without a
    world that acts on the body (obstacles, patches or a slope)."""

def run(
    cells: int = 36,
    preset: str = "calibrated-3-lobes",
    seconds: Number = 600,
    mode: str = "fast",
    *,
    friction: Optional[str] = None,
    servo: Optional[str] = None,
    sync: Optional[str] = None,
    fail: Optional[Sequence[int]] = None,
    faults: Optional[Sequence[str]] = None,
    faults_file: Optional[PathLike] = None,
    seed: int = 1,
    params: Optional[Mapping[str, Number]] = None,
    bit_flip_rate: Optional[Number] = None,
    drop_rate: Optional[Number] = None,
    world: Optional[PathLike] = None,
    trace_every: Optional[Number] = None,
    max_output_mb: Optional[Number] = None,
    morphogens: bool = False,
    out: Optional[PathLike] = None,
) -> RunResult:
    """Run the emulated ring, as ``loopy run`` does.

    The result equals the CLI's ``summary.json`` and ``trace.csv`` for the
    same arguments, to the bit (``wall_s`` and ``real_time_factor`` are
    wall-clock figures and differ run to run). The GIL is released while
    the ring runs, so threads run rings in parallel. Ctrl-C stops the run
    within a tick or so and raises ``KeyboardInterrupt``; nothing is
    written under ``out``. A keyword not listed below is a ``TypeError``.

    Args:
        cells: ring size, 3 to 16777215 (``--cells``).
        preset: parameter preset, see :func:`presets` (``--preset``).
        seconds: robot seconds, > 0 and <= 100000 (``--seconds``).
        mode: ``"fast"`` (direct exchange) or ``"fidelity"`` (every byte over
            links and servo buses). Unlike the CLI, the default is fast.
        friction: ``"viscous"`` (default) or ``"coulomb"`` (``--friction``).
        servo: ``"stiff"`` (default) or ``"torque-limited"`` (``--servo``).
        sync: cell pacing, ``"lockstep"`` (default) or as ``loopy run --help``
            lists (``--sync``).
        fail: cells whose servo torque is off from the start (``--fail``).
        faults: faults, each ``KIND:TARGET@SECONDS[+DURATION]`` such as
            ``"reboot:5@100"`` (fidelity mode; ``--fault``, repeated).
        faults_file: a file of faults, one per line (``--faults``).
        seed: seed of the initial noise and of the link faults (``--seed``).
        params: parameter overrides by paper name, e.g. ``{"beta": 300}``
            (``--param``), each within its bound.
        bit_flip_rate: probability a neighbour-link bit flips, 0 to 1.
        drop_rate: probability a neighbour-link byte is lost, 0 to 1.
        world: a world file (``--world``; docs/environment.md): obstacles,
            floor patches, a slope, a light. Bad files raise ``ValueError``
            naming the line and the key.
        trace_every: robot seconds between trace rows (default 0.05).
        max_output_mb: refuse a run whose trace would pass this size
            (``--max-output-mb``; the arrays are held to it too).
        morphogens: also return ``activator``, ``inhibitor`` and
            ``morphogen`` arrays at every trace row.
        out: also write the CLI's files (summary.json, trace.csv, omega.png,
            ring.html) into this directory.
    """

class Ring:
    """A ring you step yourself, built exactly as ``loopy run`` builds it.

    Stepping ``n`` ticks gives the same poses as ``run`` at the same robot
    time (one trace row every ``round(0.05 / dt)`` ticks by default).
    Every array it hands out is a copy.
    """

    def __init__(
        self,
        cells: int = 36,
        preset: str = "calibrated-3-lobes",
        mode: str = "fast",
        *,
        friction: Optional[str] = None,
        servo: Optional[str] = None,
        sync: Optional[str] = None,
        fail: Optional[Sequence[int]] = None,
        faults: Optional[Sequence[str]] = None,
        faults_file: Optional[PathLike] = None,
        seed: int = 1,
        params: Optional[Mapping[str, Number]] = None,
        bit_flip_rate: Optional[Number] = None,
        drop_rate: Optional[Number] = None,
        world: Optional[PathLike] = None,
    ) -> None:
        """The keywords are those of :func:`run`; faults may be scheduled up
        to the longest run (100000 s)."""
    def step(self, n: int = 1) -> None:
        """Advance ``n`` ticks, applying due faults first each tick as
        ``loopy run`` does. The GIL is released meanwhile. The ring's time
        may not pass the longest run (100000 s): ``ValueError``. Ctrl-C
        stops it between two ticks and raises ``KeyboardInterrupt``; the
        ring stays at the tick it reached (``ticks``) and may step on."""
    @property
    def cells(self) -> int:
        """Number of cells."""
    @property
    def dt(self) -> float:
        """Robot seconds per tick."""
    @property
    def ticks(self) -> int:
        """Ticks run so far."""
    @property
    def time(self) -> float:
        """Robot time now, s."""
    @property
    def state(self) -> Dict[str, FloatArray]:
        """The cells' state now: ``activator``, ``inhibitor``, ``morphogen``
        (q_act, q_inh, q_pas) and ``angles`` (joint angles, rad), each of
        shape ``(cells,)``, copied."""
    @property
    def positions(self) -> FloatArray:
        """World positions of the cells now, m, shape ``(cells, 2)``, copied."""
    def set_params(self, **params: Number) -> None:
        """Change parameters from the next tick on (a live parameter step),
        e.g. ``ring.set_params(beta=300)``; bounds as for ``--param``. The
        ring size and ``dt`` cannot change."""
    def fail(self, cell: int) -> None:
        """Turn cell ``cell``'s servo torque off (the paper's actuator failure)."""
    def inject(self, fault: str) -> None:
        """Schedule a fault ``KIND:TARGET@SECONDS[+DURATION]`` as for
        ``--fault`` (fidelity mode), its time on the ring's clock; a time
        already past acts before the next tick."""
    def summary(self) -> Dict[str, object]:
        """The summary of the run so far, as ``loopy run`` for this long
        writes it, with each fault's recovery (fidelity mode) and the world
        block (with ``world``)."""

def analyze(
    path: PathLike,
    *,
    markers: Optional[Sequence[str]] = None,
    from_: Optional[Number] = None,
    to: Optional[Number] = None,
    model: Optional[str] = None,
    params: Optional[Mapping[str, Number]] = None,
    max_gap: Optional[Number] = None,
    vertical: Optional[str] = None,
    format: Optional[str] = None,
    out: Optional[PathLike] = None,
    json: Optional[PathLike] = None,
) -> Dict[str, object]:
    """Measure a recorded motion (a loopy trace.csv, a Vicon Nexus CSV or a
    C3D file), as ``loopy analyze`` does.

    Returns what the CLI's ``--json`` file holds: ``{"window": ...,
    "summary": ...}``. Files are written only where ``out`` (a directory,
    as ``--out``) or ``json`` say; unlike the CLI there is no default
    ``analysis`` directory. ``from_`` is ``--from``; ``params`` takes only
    ``v`` and ``s``.
    """

def dispersion(
    cells: int = 36,
    preset: str = "calibrated-3-lobes",
    *,
    params: Optional[Mapping[str, Number]] = None,
) -> Dict[str, object]:
    """The linear growth rate of every ring mode, as ``loopy dispersion``.

    Returns ``k`` (modes 0..N/2) and ``growth`` (1/s) as arrays, ``band``
    (lowest, highest unstable mode) or None, ``lobes`` (the predicted lobe
    count, None for a circle) and ``fastest`` (mode k > 0, its rate).
    """

def presets() -> Dict[str, str]:
    """The parameter presets, name to description (``loopy presets``)."""

__all__: List[str]
