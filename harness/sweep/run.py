"""python -m harness sweep: many runs of one scenario over a [sweep] definition, on Dask.

Runs are grouped in batches and executed by a Dask cluster: a local one (one worker process per core, or
--workers N) by default, or an existing one (--scheduler tcp://host:port). Every finished batch is appended
to DIR/runs.jsonl at once, so an interrupted sweep resumes where it stopped: runs already in the journal are
not recomputed. DIR/sweep.json records the definition; a different sweep refuses to reuse DIR.
"""
from __future__ import annotations

import hashlib
import json
import math
import time
from pathlib import Path
from typing import Any

from ..errors import ScenarioError
from ..fmu import Pool
from ..master import resolve
from ..scenario import apply_overrides, build, load_raw
from .cluster import connect
from .definition import SweepDef, parse
from .journal import append_rows, claim_dir, read_journal, repair_journal
from .progress import Progress
from .report import write_report
from .worker import run_batch, warm_up


def prepare(path: Path, overrides: list[str]) -> tuple[dict, SweepDef, dict[str, tuple[str, bytes]], str]:
    """Read and check a sweep scenario; returns (scenario table, sweep, FMU files, fingerprint)."""
    raw = load_raw(path)
    if "variants" in raw:
        raise ScenarioError(f"{path}: a sweep scenario cannot have [[variants]]; make them grid axes")
    sweep = parse(raw.get("sweep"), str(path))
    table = apply_overrides({k: v for k, v in raw.items() if k != "sweep"}, overrides)
    sc = build(table, str(raw.get("name", path.stem)), path.parent, str(path))
    pool = Pool()
    try:
        resolve(sc, pool)                                   # FMUs, connections, sources, records
        for axis in sweep.axes:                             # every axis names a settable parameter
            inst, var = axis.split(".", 1) if "." in axis else (axis, "")
            if inst not in sc.fmus:
                raise ScenarioError(f"{path} [sweep]: axis '{axis}': no FMU instance named '{inst}'")
            v = pool.unpacked(sc.fmus[inst].path).variable(var, f"{path} [sweep] axis '{axis}'")
            if v.causality != "parameter":
                raise ScenarioError(f"{path} [sweep]: axis '{axis}' is a {v.causality} variable, not a parameter")
            if axis in sweep.random:
                value = sc.fmus[inst].parameters.get(var, v.start)
                sweep.base[axis] = float(value) if value is not None else 0.0
    finally:
        pool.close()
    fmus = {inst: (spec.path.name, spec.path.read_bytes()) for inst, spec in sc.fmus.items()}
    digest = hashlib.sha256(json.dumps([table, sweep.as_dict()], sort_keys=True, default=str).encode())
    for name, blob in sorted(fmus.values()):
        digest.update(name.encode() + hashlib.sha256(blob).digest())
    return table, sweep, fmus, digest.hexdigest()


def run_sweep(path: str | Path, out: str | Path, scheduler: str | None = None, workers: int | None = None,
              overrides: list[str] | None = None, stop_after: int | None = None, quiet: bool = False,
              batch: int | None = None) -> dict[str, Any]:
    """Run (or resume) a sweep; returns the summary dictionary also written to DIR/summary.json."""
    path, out = Path(path), Path(out)
    table, sweep, fmus, fingerprint = prepare(path, overrides or [])
    try:
        claim_dir(out, fingerprint, sweep)
    except OSError as e:
        raise ScenarioError(f"{out}: output folder is not writable ({e.strerror})") from None
    repair_journal(out)
    done = read_journal(out)
    todo = [i for i in range(sweep.n_runs) if i not in done]
    if stop_after is not None:
        todo = todo[:stop_after]
    name = str(table.get("name", path.stem))
    timing = {"startup_s": 0.0, "exec_s": 0.0, "runs_executed": len(todo)}
    if todo:
        progress = Progress(sweep.n_runs, len(done), quiet)
        t0 = time.perf_counter()
        client, cluster = connect(scheduler, workers)
        client.run(warm_up)                                   # imports on every worker, part of start-up
        t1 = time.perf_counter()
        timing["startup_s"] = t1 - t0
        try:
            n_workers = max(1, len(client.scheduler_info().get("workers", {})) or (workers or 1))
            size = batch or max(1, min(25, math.ceil(len(todo) / (8 * n_workers))))
            batches = [todo[k:k + size] for k in range(0, len(todo), size)]
            files = client.scatter(fmus, broadcast=True)          # FMUs travel once per worker, as bytes
            from dask.distributed import as_completed
            futures = [client.submit(run_batch, table, name, str(path.parent.resolve()), files,
                                     [(i, sweep.params(i)) for i in b], pure=False) for b in batches]
            for fut in as_completed(futures):
                rows = fut.result()
                append_rows(out, rows)
                progress.update(len(rows))
            timing["exec_s"] = time.perf_counter() - t1
        finally:
            progress.close()
            client.close()
            if cluster is not None:
                cluster.close()
    summary = write_report(out, sweep, read_journal(out), name)
    return {**summary, "timing": timing}          # timing is not written: summary files stay reproducible
