"""What a sweep worker runs: a batch of runs of one scenario, FMUs received as file contents.

Each worker process writes every FMU once (named by its content hash) and keeps one Pool, so the FMUs
are extracted and instantiated once per worker and reset between runs. Nothing here holds a handle that
crosses processes: a batch carries the scenario table, the FMU bytes and (index, parameters) pairs.
"""
from __future__ import annotations

import atexit
import copy
import hashlib
import tempfile
import time
from pathlib import Path
from typing import Any

from .. import master
from ..errors import FmuError, RunError, ScenarioError
from ..files import write_atomic
from ..fmu import Pool
from ..results.outputs import compute_metrics
from ..scenario import build, split_name

_POOL: Pool | None = None
_DIR: Path | None = None


def _pool() -> Pool:
    global _POOL
    if _POOL is None:
        _POOL = Pool()
        atexit.register(_POOL.close)
    return _POOL


def _fmu_file(name: str, blob: bytes) -> Path:
    """The FMU written to this worker's cache folder, once per content."""
    global _DIR
    if _DIR is None:
        _DIR = Path(tempfile.mkdtemp(prefix="sweep-fmus-"))
    path = _DIR / hashlib.sha256(blob).hexdigest()[:16] / name
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, lambda tmp: tmp.write_bytes(blob))
    return path


def warm_up() -> bool:
    """Import what a run needs (numpy, fmpy, the harness) before the first batch arrives."""
    from ..results import outputs  # noqa: F401
    return True


def with_parameters(raw: dict, params: dict[str, Any]) -> dict:
    """Copy of a raw scenario table with 'instance.param' values set."""
    out = copy.deepcopy(raw)
    for qualified, value in params.items():
        inst, p = split_name(qualified, "sweep axis")
        out["fmus"][inst].setdefault("parameters", {})[p] = value
    return out


def run_one(raw: dict, name: str, base_dir: Path, index: int, params: dict[str, Any], pool: Pool) -> dict:
    """One run of the sweep: a result row (never an exception: failures carry their reason)."""
    start = time.perf_counter()
    row: dict[str, Any] = {"index": index, "params": params, "status": "ok", "reason": "", "metrics": {}}
    try:
        sc = build(with_parameters(raw, params), f"{name}[{index}]", base_dir, f"{name} run {index}")
        r = master.run(sc, pool)
        row["metrics"] = compute_metrics(r)
        if "diverged" in r.meta:
            row["status"], row["reason"] = "diverged", r.meta["diverged"]
    except (RunError, FmuError, ScenarioError) as e:
        row["status"], row["reason"] = "failed", str(e)
    row["wall_s"] = time.perf_counter() - start
    return row


def run_batch(raw: dict, name: str, base_dir: str, fmus: dict[str, tuple[str, bytes]],
              runs: list[tuple[int, dict[str, Any]]]) -> list[dict]:
    """Run (index, parameters) pairs; `fmus` maps instance -> (file name, bytes)."""
    table = copy.deepcopy(raw)
    for inst, (fname, blob) in fmus.items():
        table["fmus"][inst]["path"] = str(_fmu_file(fname, blob))
    return [run_one(table, name, Path(base_dir), index, params, _pool()) for index, params in runs]
