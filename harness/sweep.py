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
import os
import sys
import time
from pathlib import Path
from typing import Any

from .fmu import Pool
from .master import resolve
from .scenario import ScenarioError, apply_overrides, build, load_raw
from .sweep_def import SweepDef, parse
from .sweep_report import write_report
from .sweep_worker import run_batch, warm_up

JOURNAL, DEFINITION = "runs.jsonl", "sweep.json"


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


def read_journal(out: Path) -> dict[int, dict]:
    """Rows of the finished runs (a torn last line, from a crash while writing, is ignored)."""
    rows = {}
    path = out / JOURNAL
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            rows[row["index"]] = row
    return rows


def _repair_journal(out: Path) -> None:
    """Drop a torn last line (a crash while writing) so that new rows start on a line of their own."""
    path = out / JOURNAL
    if path.exists():
        text = path.read_text()
        if text and not text.endswith("\n"):
            path.write_text(text[:text.rfind("\n") + 1])


def _append(out: Path, rows: list[dict]) -> None:
    with open(out / JOURNAL, "a") as f:
        for row in rows:
            f.write(json.dumps(row, sort_keys=True) + "\n")
        f.flush()
        os.fsync(f.fileno())


def _claim_dir(out: Path, fingerprint: str, sweep: SweepDef) -> None:
    out.mkdir(parents=True, exist_ok=True)
    meta = out / DEFINITION
    if meta.exists():
        old = json.loads(meta.read_text())
        if old.get("fingerprint") != fingerprint:
            raise ScenarioError(f"{out}: holds the results of a different sweep; use another --out")
    else:
        meta.write_text(json.dumps({"fingerprint": fingerprint, "n_runs": sweep.n_runs, "sweep": sweep.as_dict()},
                                   indent=2, default=str) + "\n")


class _Progress:
    def __init__(self, total: int, done: int, quiet: bool):
        self.total, self.done, self.quiet, self.start, self.first = total, done, quiet, time.perf_counter(), done

    def update(self, n: int) -> None:
        self.done += n
        if self.quiet:
            return
        rate = (self.done - self.first) / max(1e-9, time.perf_counter() - self.start)
        left = (self.total - self.done) / rate if rate > 0 else float("nan")
        width = 30
        bar = "#" * int(width * self.done / self.total)
        print(f"\rsweep [{bar:<{width}}] {self.done}/{self.total} runs, about {left:.0f} s left ",
              end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if not self.quiet:
            print(file=sys.stderr)


def _client(scheduler: str | None, workers: int | None):
    from dask.distributed import Client, LocalCluster
    if scheduler:
        return Client(scheduler), None
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    return Client(cluster), cluster


def run_sweep(path: str | Path, out: str | Path, scheduler: str | None = None, workers: int | None = None,
              overrides: list[str] | None = None, stop_after: int | None = None, quiet: bool = False,
              batch: int | None = None) -> dict[str, Any]:
    """Run (or resume) a sweep; returns the summary dictionary also written to DIR/summary.json."""
    path, out = Path(path), Path(out)
    table, sweep, fmus, fingerprint = prepare(path, overrides or [])
    try:
        _claim_dir(out, fingerprint, sweep)
    except OSError as e:
        raise ScenarioError(f"{out}: output folder is not writable ({e.strerror})") from None
    _repair_journal(out)
    done = read_journal(out)
    todo = [i for i in range(sweep.n_runs) if i not in done]
    if stop_after is not None:
        todo = todo[:stop_after]
    name = str(table.get("name", path.stem))
    timing = {"startup_s": 0.0, "exec_s": 0.0, "runs_executed": len(todo)}
    if todo:
        progress = _Progress(sweep.n_runs, len(done), quiet)
        t0 = time.perf_counter()
        client, cluster = _client(scheduler, workers)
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
                _append(out, rows)
                progress.update(len(rows))
            timing["exec_s"] = time.perf_counter() - t1
        finally:
            progress.close()
            client.close()
            if cluster is not None:
                cluster.close()
    summary = write_report(out, sweep, read_journal(out), name)
    return {**summary, "timing": timing}          # timing is not written: summary files stay reproducible
