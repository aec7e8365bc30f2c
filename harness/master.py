"""Fixed-step co-simulation master for FMI 2.0 Co-Simulation FMUs.

Communication points are t_n = start + n H (never accumulated). At every point the master
1. sets every source-driven input to its source value at t_n,
2. copies every connection (in the order listed) from its output to its input,
3. records the chosen variables (every k-th point),
4. steps the FMUs from t_n to t_n + H in the order of the [fmus] tables:
   - gauss-seidel (default): before an FMU steps, its connected inputs are refreshed from the current
     outputs, so an FMU later in the order sees the t_{n+1} outputs of the FMUs before it (no delay on
     those connections) and an FMU earlier in the order sees t_n values held over the step (one-step
     delay);
   - jacobi: no refresh; every connection carries its t_n value, held over [t_n, t_{n+1}].
The native loop (harness/native) and the Python loop below implement exactly this; the Python loop is
the reference the tests compare against and the fallback when the native library is not built.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import native
from fmpy.fmi1 import FMICallException

from .errors import FmuError, RunError, ScenarioError
from .fmu import Instance, Pool
from .limits import check_record_size
from .scenario import Scenario, split_name
from .signals import Signal, make_source

CHUNK = 20_000          # communication steps per native call (progress and divergence checks in between)
CHUNK_SECONDS = 0.5     # with a deadline or progress display: chunks of about this much compute
FIRST_CHUNK = 16        # steps of the first (timing) chunk when chunks are sized by compute time


@dataclass
class Wiring:
    """The scenario resolved against the FMUs: indices and value references."""
    names: list[str]
    instances: list[Instance]
    conns: list[tuple[int, int, int, int]]          # src fmu, src vr, dst fmu, dst vr
    sources: list[tuple[int, int, Signal]]          # dst fmu, dst vr, signal
    record: list[str]
    rec: list[tuple[int, int]]                      # fmu, vr


@dataclass
class RunResult:
    """Recorded trajectories of one run."""
    name: str
    scenario: Scenario
    time: np.ndarray
    columns: dict[str, np.ndarray]
    wall_time: float
    engine: str
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def us_per_step(self) -> float:
        return self.wall_time / max(1, self.scenario.n_steps) * 1e6


def _check_type(inst: str, var: Any, value: Any, where: str) -> None:
    """The value of a [parameters] entry must match the variable's FMI type."""
    if var.type == "Real":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"{where}: {inst}.{var.name} is Real, got {value!r}")
        return
    if var.type == "Integer":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"{where}: {inst}.{var.name} is Integer, got {value!r}")
        return
    if var.type == "Boolean":
        if not isinstance(value, bool):
            raise ScenarioError(f"{where}: {inst}.{var.name} is Boolean (true/false), got {value!r}")
        return
    raise ScenarioError(f"{where}: {inst}.{var.name} has type {var.type}, which cannot be set")


def resolve(sc: Scenario, pool: Pool) -> Wiring:
    """Check every name of the scenario against the FMUs; instances come fresh (or reset) from the pool."""
    where = str(sc.source_file or sc.name)
    for spec in sc.fmus.values():
        pool.unpacked(spec.path)                                 # FMU exists and is readable
    names = list(sc.fmus)
    index = {n: i for i, n in enumerate(names)}

    def lookup(qualified: str, what: str, causality: set[str] | None = None) -> tuple[int, Any]:
        inst, var = split_name(qualified, f"{where}: {what}")
        if inst not in index:
            raise ScenarioError(f"{where}: {what} '{qualified}': no FMU instance named '{inst}'")
        v = pool.unpacked(sc.fmus[inst].path).variable(var, f"{where}: {what} '{qualified}'")
        if causality and v.causality not in causality:
            raise ScenarioError(f"{where}: {what} '{qualified}' is a {v.causality} variable, "
                                f"not {' or '.join(sorted(causality))}")
        if v.type != "Real":
            raise ScenarioError(f"{where}: {what} '{qualified}' is {v.type}; only Real variables can be used here")
        return index[inst], v

    driven: dict[str, str] = {}
    conns = []
    for c in sc.connections:
        sf, sv = lookup(c.src, "connection from", {"output"})
        df, dv = lookup(c.dst, "connection to", {"input"})
        if c.dst in driven:
            raise ScenarioError(f"{where}: input '{c.dst}' is driven twice ({driven[c.dst]} and {c.src})")
        driven[c.dst] = c.src
        conns.append((sf, sv.valueReference, df, dv.valueReference))
    sources = []
    for dst, spec in sc.sources.items():
        df, dv = lookup(dst, "source for", {"input"})
        if dst in driven:
            raise ScenarioError(f"{where}: input '{dst}' is driven twice ({driven[dst]} and a {spec['type']} source)")
        driven[dst] = f"a {spec['type']} source"
        base = sc.source_file.parent if sc.source_file else Path.cwd()
        sources.append((df, dv.valueReference, make_source(spec, base, f"{where} [sources] '{dst}'")))
    if sc.record is None:                                        # default: all outputs and driven inputs
        record = [f"{n}.{v.name}" for n in names for v in pool.unpacked(sc.fmus[n].path).md.modelVariables
                  if v.type == "Real" and (v.causality == "output" or f"{n}.{v.name}" in driven)]
    else:
        record = list(dict.fromkeys(sc.record))
    rec = []
    for q in record:
        f, v = lookup(q, "recorded variable")
        rec.append((f, v.valueReference))
    for n in names:                                              # parameter names and types, before running
        un = pool.unpacked(sc.fmus[n].path)
        for p, value in sc.fmus[n].parameters.items():
            v = un.variable(p, f"{where} [fmus.{n}.parameters]")
            if v.causality not in ("parameter", "input") and v.initial != "exact":
                raise ScenarioError(f"{where} [fmus.{n}.parameters]: {n}.{p} is a {v.causality} variable "
                                    "without a start value and cannot be set")
            _check_type(n, v, value, f"{where} [fmus.{n}.parameters]")
    instances = [pool.instance(sc.fmus[n].path, n) for n in names]
    return Wiring(names, instances, conns, sources, record, rec)


def _initialize(sc: Scenario, w: Wiring) -> None:
    """setupExperiment, parameters, initialization mode with the inputs of t0 set, exit."""
    for i, inst in enumerate(w.instances):
        inst.call("fmi2SetupExperiment", inst.fmu.setupExperiment, None, sc.start_time, sc.stop_time)
        inst.set(**sc.fmus[w.names[i]].parameters)
        inst.call("fmi2EnterInitializationMode", inst.fmu.enterInitializationMode)
    t0 = np.array([sc.start_time])
    for f, vr, sig in w.sources:
        inst = w.instances[f]
        inst.call("setting a source value", inst.fmu.setReal, [vr], [float(sig(t0)[0])])
    for sf, svr, df, dvr in w.conns:
        value = w.instances[sf].call("reading a connection", w.instances[sf].fmu.getReal, [svr])
        w.instances[df].call("setting a connection", w.instances[df].fmu.setReal, [dvr], value)
    for inst in w.instances:
        inst.call("fmi2ExitInitializationMode", inst.fmu.exitInitializationMode)


class _Stop(Exception):
    """Raised inside the Python loop to end the chunk with a Failure."""

    def __init__(self, failure: native.Failure):
        self.failure = failure


def _python_chunk(sc: Scenario, w: Wiring, n0: int, n_steps: int, src_values: np.ndarray, out: np.ndarray,
                  final_row: int) -> native.Failure | None:
    """Reference implementation of native.cosim_run (same calls in the same order, same failure kinds);
    None on success, else the Failure."""
    fmus = [i.fmu for i in w.instances]
    jacobi = sc.coupling == "jacobi"

    def checked(fn, f: int, n: int, call: str, where: str, item: int, *args):
        try:
            return fn(*args)
        except FMICallException as e:
            raise _Stop(native.Failure(native.STATUS, f, n, call, where, item, int(e.status))) from None

    def copy(k: int, n: int) -> None:
        sf, svr, df, dvr = w.conns[k]
        v = checked(fmus[sf].getReal, sf, n, "fmi2GetReal", "connection", k, [svr])
        if not math.isfinite(v[0]):
            raise _Stop(native.Failure(native.NON_FINITE, sf, n, "fmi2GetReal", "connection", k))
        checked(fmus[df].setReal, df, n, "fmi2SetReal", "connection", k, [dvr], v)

    def sample(n: int, i: int, row: int) -> None:
        for k, (f, vr, _) in enumerate(w.sources):
            checked(fmus[f].setReal, f, n, "fmi2SetReal", "source", k, [vr], [float(src_values[i, k])])
        for k in range(len(w.conns)):
            copy(k, n)
        if row >= 0:
            for k, (f, vr) in enumerate(w.rec):
                out[row, k] = checked(fmus[f].getReal, f, n, "fmi2GetReal", "record", k, [vr])[0]
                if not math.isfinite(out[row, k]):
                    raise _Stop(native.Failure(native.NON_FINITE, f, n, "fmi2GetReal", "record", k))

    try:
        for i in range(n_steps):
            n = n0 + i
            t = sc.start_time + n * sc.step
            sample(n, i, n // sc.record_every if n % sc.record_every == 0 else -1)
            for j, fmu in enumerate(fmus):
                if not jacobi and j > 0:
                    for k, c in enumerate(w.conns):
                        if c[2] == j:
                            copy(k, n)
                checked(fmu.doStep, j, n, "fmi2DoStep", "doStep", -1, t, sc.step)
        if final_row >= 0:
            sample(n0 + n_steps, n_steps, final_row)
    except _Stop as stop:
        return stop.failure
    return None


class Diverged(RunError):
    """A recorded value became non-finite or left the declared bound."""

    def __init__(self, message: str, row: int):
        super().__init__(message)
        self.row = row


def _check_divergence(sc: Scenario, w: Wiring, rec: np.ndarray, rows: slice, times: np.ndarray) -> None:
    block = rec[rows]
    bad = ~np.isfinite(block) | (np.abs(block) > sc.divergence_bound)
    if bad.any():
        r, k = np.argwhere(bad)[0]
        value = block[r, k]
        why = "non-finite" if not math.isfinite(value) else f"beyond the bound {sc.divergence_bound:g}"
        raise Diverged(f"{sc.name}: diverged: {w.record[k]} = {value:g} ({why}) at t = {times[rows][r]:.6g} s",
                       rows.start + int(r))


NON_FINITE_CATEGORY = "logNonFinite"      # log category our FMUs use when a step made a value non-finite


def _fmu_failure(sc: Scenario, w: Wiring, rec: np.ndarray, times: np.ndarray, n: int,
                 failure: native.Failure) -> None:
    """A chunk stopped at communication point `failure.step`: a divergence if the recorded rows before it say
    so, if a value read from an FMU was non-finite, or if the FMU refused its step because a value became
    non-finite (its error's log category says so); else an FMU error."""
    every = sc.record_every
    step = failure.step
    _check_divergence(sc, w, rec, slice(n // every, (step - 1) // every + 1), times)
    t_fail = sc.start_time + step * sc.step
    row = min(len(times) - 1, max(0, (step - 1) // every + 1))
    name = w.names[failure.fmu]
    if failure.kind == native.NON_FINITE:
        what = (w.record[failure.item] if failure.where == "record"
                else f"the connection {_connection_name(w, failure.item)}")
        raise Diverged(f"{sc.name}: diverged: {what} is non-finite at t = {t_fail:.6g} s", row)
    inst = w.instances[failure.fmu]
    message = inst.last_error()
    if inst.last_error_category() == NON_FINITE_CATEGORY:
        raise Diverged(f"{sc.name}: diverged: {name} at t = {t_fail:.6g} s: {message}", row)
    raise RunError(f"{sc.name}: {name}: {failure.call} failed at t = {t_fail:.6g} s: {message}")


def _connection_name(w: Wiring, k: int) -> str:
    sf, svr, df, dvr = w.conns[k]
    src = next(v.name for v in w.instances[sf].md.modelVariables if v.valueReference == svr and v.type == "Real")
    dst = next(v.name for v in w.instances[df].md.modelVariables if v.valueReference == dvr and v.type == "Real")
    return f"{w.names[sf]}.{src} -> {w.names[df]}.{dst}"


class Timeout(RunError):
    """A run passed its wall-clock deadline (checked between chunks)."""


def _next_chunk(m_prev: int, elapsed: float, timed: bool) -> int:
    """Steps of the next chunk: CHUNK, or with a deadline/progress about CHUNK_SECONDS of compute (growing
    at most 8x per chunk, so that a run whose steps get slower is still checked about every CHUNK_SECONDS)."""
    if not timed:
        return CHUNK
    if elapsed <= 0:
        return min(CHUNK, 8 * m_prev)
    return max(1, min(CHUNK, 8 * m_prev, int(m_prev * CHUNK_SECONDS / elapsed)))


def _progress_bar(sc: Scenario, enabled: bool):
    """A tqdm bar over simulated time (disabled when quiet or when stderr is not a terminal)."""
    from tqdm import tqdm
    return tqdm(total=round(sc.stop_time - sc.start_time, 9), unit="s sim", desc=sc.name, leave=False,
                disable=None if enabled else True, delay=1.0,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| t = {n:.4g}/{total:.4g} s [{elapsed}<{remaining}]")


def run(sc: Scenario, pool: Pool, engine: str = "auto", progress: bool = False,
        deadline: float | None = None) -> RunResult:
    """Run one scenario with FMUs from `pool`; engine 'native', 'python' or 'auto' (native if built).

    `deadline` (a time.monotonic() value): checked between chunks (sized to about CHUNK_SECONDS of compute
    each); a run still going then raises Timeout. `progress`: a progress bar on a terminal's stderr."""
    w = resolve(sc, pool)
    check_record_size(sc, len(w.rec))                       # before anything is allocated or initialized
    if engine == "auto":
        engine = "native" if native.available() else "python"
    try:
        _initialize(sc, w)
    except FmuError as e:
        raise RunError(f"{sc.name}: initialization failed: {e}") from None
    N, every = sc.n_steps, sc.record_every
    n_rows = N // every + 1 + (1 if N % every else 0)
    times = sc.start_time + np.minimum(np.arange(n_rows) * every, N) * sc.step
    rec = np.full((n_rows, len(w.rec)), np.nan)
    loop = native.Loop(w, sc, rec) if engine == "native" else None
    start = time.perf_counter()
    timed = deadline is not None or progress
    bar = _progress_bar(sc, progress)
    n, m = 0, FIRST_CHUNK if timed else CHUNK
    diverged = None
    try:
        while n < N:
            m = min(m, N - n)
            t_start = time.perf_counter()
            final_row = n_rows - 1 if n + m == N else -1
            t_chunk = sc.start_time + np.arange(n, n + m + 1) * sc.step
            src = np.empty((m + 1, len(w.sources)))
            for k, (_, _, sig) in enumerate(w.sources):
                src[:, k] = sig(t_chunk)
            if loop is not None:
                failure = loop.run(sc.start_time, sc.step, n, m, src, final_row)
            else:
                failure = _python_chunk(sc, w, n, m, src, rec, final_row)
            try:
                if failure is None:  # rows of the points n .. n + m - 1 (and the final row) are written now
                    last = n_rows if final_row >= 0 else (n + m - 1) // every + 1
                    _check_divergence(sc, w, rec, slice(n // every, last), times)
                else:
                    _fmu_failure(sc, w, rec, times, n, failure)
            except Diverged as d:
                if sc.on_divergence != "record":
                    raise
                diverged = d
                break
            n += m
            bar.update(round(m * sc.step, 9))
            if deadline is not None and n < N and time.monotonic() > deadline:
                raise Timeout(f"{sc.name}: timeout: stopped at t = {sc.start_time + n * sc.step:.6g} s of "
                              f"{sc.stop_time:g} s after {time.perf_counter() - start:.3g} s of wall-clock time")
            m = _next_chunk(m, time.perf_counter() - t_start, timed)
    finally:
        bar.close()
    wall = time.perf_counter() - start
    if diverged is not None:                      # keep what was recorded before the divergence
        keep = diverged.row
        return RunResult(sc.name, sc, times[:keep], {q: rec[:keep, k] for k, q in enumerate(w.record)}, wall,
                         engine, {"diverged": str(diverged), "diverged_at": float(times[diverged.row])})
    for inst in w.instances:
        inst.call("fmi2Terminate", inst.fmu.terminate)
    return RunResult(sc.name, sc, times, {q: rec[:, k] for k, q in enumerate(w.record)}, wall, engine)


def check_parameter(inst: str, var: Any, value: Any, where: str) -> None:
    """The check resolve() applies to a [parameters] value (its FMI type), for callers that blame another
    source (a command-line option)."""
    _check_type(inst, var, value, where)


def initialize(sc: Scenario, w: Wiring) -> None:
    """What run() does before its first step (setupExperiment, parameters, initialization mode); an FMU that
    refuses raises RunError as in run()."""
    try:
        _initialize(sc, w)
    except FmuError as e:
        raise RunError(f"{sc.name}: initialization failed: {e}") from None
