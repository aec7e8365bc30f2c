"""The jobs a runner child executes for `harness run` / `compare` (the sweep's are in harness.sweep.worker).

The child keeps one FMU pool across the runs of a command (FMUs extracted and instantiated once, reset
between runs), closed when the child exits.
"""
from __future__ import annotations

import atexit
import time
from typing import Any

from ..fmu import Pool

_pool: Pool | None = None


def _the_pool() -> Pool:
    global _pool
    if _pool is None:
        _pool = Pool()
        atexit.register(_pool.close)
    return _pool


def run_scenario(sc: Any, engine: str, progress: bool, timeout: float | None) -> tuple[Any, dict]:
    """One run and its metrics (harness.cli's unit of work); `timeout` seconds of wall-clock time, checked
    between chunks (the parent kills the child if a call never returns)."""
    from .. import master
    from ..results.outputs import compute_metrics
    deadline = None if timeout is None else time.monotonic() + timeout
    r = master.run(sc, _the_pool(), engine=engine, progress=progress, deadline=deadline)
    return r, compute_metrics(r)
