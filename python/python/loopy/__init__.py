"""Loopy from Python: run the ring of servo cells, step it, measure motion.

The work is done by the Rust emulator (``ring-emulator``); this package is a
thin layer over it. Every keyword is checked by the ``loopy`` command line's
own parsers, so an error reads as the CLI's does. See ``help(loopy.run)``.
"""

from .loopy import Ring, RunResult, __version__, analyze, dispersion, presets, run

__all__ = ["Ring", "RunResult", "analyze", "dispersion", "presets", "run", "__version__"]
