"""Fixed-step co-simulation master for FMI 2.0 and 3.0 Co-Simulation FMUs, every scalar type (harness.types).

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
the reference the tests compare against and the fallback when the native library is not built. The native
loop runs systems of FMI 2.0 FMUs that move Real, Integer, Enumeration and Boolean values; a system with a
String connection, source or recorded variable, or with an FMI 3.0 FMU, runs in the typed Python loop.

An FMU may end the run itself (fmi2DoStep returns fmi2Discard with fmi2Terminated true; fmi3DoStep sets
terminateSimulation): the run stops there, keeps every row recorded until then and says `stopped by
<instance> at t = ...` (RunResult.meta["stopped"]).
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
from fmpy.fmi2 import FMU2Slave

from . import types
from .errors import FmuError, RunError, ScenarioError
from .fmu import FMI2_DISCARD, Instance, Pool, check_interface
from .isolation import record as call_record
from .limits import check_record_size
from .scenario import Scenario, split_name
from .signals import Signal, make_source

CHUNK = 20_000          # communication steps per native call (progress and divergence checks in between)
CHUNK_SECONDS = 0.5     # with a deadline or progress display: chunks of about this much compute
FIRST_CHUNK = 16        # steps of the first (timing) chunk when chunks are sized by compute time
TERMINATED = 4          # Failure kind of the Python loop: an FMI 3.0 FMU set terminateSimulation


@dataclass
class Wiring:
    """The scenario resolved against the FMUs: indices and value references."""
    names: list[str]
    instances: list[Instance]
    conns: list[tuple[int, int, int, int]]          # src fmu, src vr, dst fmu, dst vr
    sources: list[tuple[int, int, Signal]]          # dst fmu, dst vr, signal
    record: list[str]
    rec: list[tuple[int, int]]                      # fmu, vr
    conn_types: list[tuple[str, str]] = field(default_factory=list)    # FMI types of both ends
    conn_names: list[str] = field(default_factory=list)                # 'a.y -> b.u'
    source_types: list[str] = field(default_factory=list)
    rec_types: list[str] = field(default_factory=list)
    rec_index: list[tuple[int, int] | None] = field(default_factory=list)  # array element (index, size)

    @property
    def native_types(self) -> bool:
        """Only FMI 2.0 FMUs moving Real, Integer, Enumeration and Boolean values: what the native loop runs
        (and what a float64 recording holds exactly)."""
        moved = [t for c in self.conn_types for t in c] + self.source_types + self.rec_types
        fmi2_cs = all(isinstance(i.fmu, FMU2Slave) or (i.isolated and not i.fmi3) for i in self.instances)
        return (fmi2_cs and all(t in native.TYPES for t in moved)
                and not any(self.rec_index))

    @property
    def float_rec(self) -> list[int]:
        """Indices of the recorded variables of a float type (the ones checked for divergence)."""
        return [k for k, t in enumerate(self.rec_types) if types.kind(t) == "float"]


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
    """The value of a [parameters] entry must match the variable's FMI type (harness.types.value_error)."""
    why = types.value_error(var, value)
    if why is not None:
        raise ScenarioError(f"{where}: {inst}.{var.name} {why}")


def resolve(sc: Scenario, pool: Pool) -> Wiring:
    """Check every name of the scenario against the FMUs; instances come fresh (or reset) from the pool."""
    where = str(sc.source_file or sc.name)
    for inst_name, spec in sc.fmus.items():                      # FMU exists, is readable, has the interface
        check_interface(pool.unpacked(spec.path), spec.interface, f"{where} [fmus.{inst_name}]")
    names = list(sc.fmus)
    index = {n: i for i, n in enumerate(names)}

    def lookup(qualified: str, what: str, causality: set[str] | None = None, arrays: bool = False) -> tuple[int, Any]:
        inst, var = split_name(qualified, f"{where}: {what}")
        if inst not in index:
            raise ScenarioError(f"{where}: {what} '{qualified}': no FMU instance named '{inst}'")
        v = pool.unpacked(sc.fmus[inst].path).variable(var, f"{where}: {what} '{qualified}'")
        if causality and v.causality not in causality:
            raise ScenarioError(f"{where}: {what} '{qualified}' is a {v.causality} variable, "
                                f"not {' or '.join(sorted(causality))}")
        why = types.unsupported(v)
        if why is not None and not (arrays and types.array_size(v) is not None):
            if arrays and getattr(v, "dimensions", None):
                why = "is an array whose size is set by another variable; only fixed-size arrays are recorded"
            raise ScenarioError(f"{where}: {what} '{qualified}' {why}")
        return index[inst], v

    driven: dict[str, str] = {}
    conns, conn_types, conn_names = [], [], []
    for c in sc.connections:
        sf, sv = lookup(c.src, "connection from", {"output"})
        df, dv = lookup(c.dst, "connection to", {"input"})
        if c.dst in driven:
            raise ScenarioError(f"{where}: input '{c.dst}' is driven twice ({driven[c.dst]} and {c.src})")
        if not types.compatible(sv.type, dv.type):
            raise ScenarioError(f"{where}: connection {c.src} ({sv.type}) -> {c.dst} ({dv.type}): the types "
                                "do not match (the same type, Integer -> Real or a wider integer)")
        driven[c.dst] = c.src
        conns.append((sf, sv.valueReference, df, dv.valueReference))
        conn_types.append((sv.type, dv.type))
        conn_names.append(f"{c.src} -> {c.dst}")
    sources, source_types = [], []
    for dst, spec in sc.sources.items():
        if spec.get("input_file"):                               # a column of [fmus.X] input_file
            spec = {k: v for k, v in spec.items() if k != "input_file"}
            df, dv = lookup(dst, f"input_file {Path(spec['file']).name}: column", {"input"})
        else:
            df, dv = lookup(dst, "source for", {"input"})
        if dst in driven:
            raise ScenarioError(f"{where}: input '{dst}' is driven twice ({driven[dst]} and a {spec['type']} source)")
        driven[dst] = f"a {spec['type']} source"
        base = sc.source_file.parent if sc.source_file else Path.cwd()
        sources.append((df, dv.valueReference, make_source(spec, base, f"{where} [sources] '{dst}'", dv)))
        source_types.append(dv.type)
    if sc.record is None:                                        # default: all outputs and driven inputs
        wanted = [f"{n}.{v.name}" for n in names for v in pool.unpacked(sc.fmus[n].path).md.modelVariables
                  if (types.unsupported(v) is None or types.array_size(v) is not None)
                  and (v.causality == "output" or f"{n}.{v.name}" in driven)]
    else:
        wanted = list(dict.fromkeys(sc.record))
    record, rec, rec_types, rec_index = [], [], [], []
    for q in wanted:                             # a fixed-size array: one column per element, 'name[i]' (1-based)
        f, v = lookup(q, "recorded variable", arrays=True)
        size = types.array_size(v)
        for i in range(size or 1):
            record.append(f"{q}[{i + 1}]" if size else q)
            rec.append((f, v.valueReference))
            rec_types.append(v.type)
            rec_index.append((i, size) if size else None)
    for n in names:                                              # parameter names and types, before running
        un = pool.unpacked(sc.fmus[n].path)
        for p, value in sc.fmus[n].parameters.items():
            v = un.variable(p, f"{where} [fmus.{n}.parameters]")
            if v.causality not in ("parameter", "input") and v.initial != "exact":
                raise ScenarioError(f"{where} [fmus.{n}.parameters]: {n}.{p} is a {v.causality} variable "
                                    "without a start value and cannot be set")
            _check_type(n, v, value, f"{where} [fmus.{n}.parameters]")
    instances = [pool.instance(sc.fmus[n].path, n, sc.fmus[n].interface, sc.fmus[n].isolation) for n in names]
    return Wiring(names, instances, conns, sources, record, rec, conn_types, conn_names, source_types, rec_types,
                  rec_index)


def _converter(type_name: str):
    """Source values (NumPy scalars) as the Python value the set function of `type_name` takes."""
    return {"float": float, "int": int, "enum": int, "bool": bool, "str": str}[types.kind(type_name)]


def _initialize(sc: Scenario, w: Wiring) -> None:
    """setupExperiment, parameters, initialization mode with the inputs of t0 set, exit."""
    for i, inst in enumerate(w.instances):
        inst.setup(sc.start_time, sc.stop_time)
        inst.set(**sc.fmus[w.names[i]].parameters)
        inst.enter_initialization()
    t0 = np.array([sc.start_time])
    for (f, vr, sig), t in zip(w.sources, w.source_types):
        inst = w.instances[f]
        inst.call("setting a source value", inst.setter(t), [vr], [_converter(t)(sig(t0)[0])])
    for (sf, svr, df, dvr), (ts, td) in zip(w.conns, w.conn_types):
        value = w.instances[sf].call("reading a connection", w.instances[sf].getter(ts), [svr])
        w.instances[df].call("setting a connection", w.instances[df].setter(td), [dvr], value)
    for inst in w.instances:
        inst.exit_initialization()


class _Stop(Exception):
    """Raised inside the Python loop to end the chunk with a Failure."""

    def __init__(self, failure: native.Failure):
        self.failure = failure


def _python_chunk(sc: Scenario, w: Wiring, n0: int, n_steps: int, src_values: np.ndarray, out: np.ndarray,
                  final_row: int) -> native.Failure | None:
    """Reference implementation of native.cosim_run (same calls in the same order, same failure kinds) for
    every type and FMI version; None on success, else the Failure. An FMI 3.0 FMU that sets
    terminateSimulation ends the chunk after that communication step: the other FMUs finish the step, the
    point after it is sampled into the next row and the Failure has kind TERMINATED and that point as step."""
    fmus = [i.fmu for i in w.instances]
    jacobi = sc.coupling == "jacobi"
    def fn(f: int, what: str, t: str) -> str:                           # 'fmi2GetReal', 'fmi3SetInt64', ...
        fmi3 = w.instances[f].fmi3
        return f"fmi{3 if fmi3 else 2}{what}{'Int64' if fmi3 and t == 'Enumeration' else t}"
    conns = []
    for (sf, svr, df, dvr), (ts, td) in zip(w.conns, w.conn_types):
        conns.append((sf, w.instances[sf].getter(ts), [svr], df, w.instances[df].setter(td), [dvr],
                      types.kind(ts) == "float", fn(sf, "Get", ts), fn(df, "Set", td)))
    sources = [(f, w.instances[f].setter(t), [vr], _converter(t), fn(f, "Set", t))
               for (f, vr, _), t in zip(w.sources, w.source_types)]
    def element(get, i: int, size: int):                               # one element of an array variable
        return lambda vr: [get(vr, size)[i]]
    recs = [(f, w.instances[f].getter(t) if ix is None else element(w.instances[f].getter(t), *ix), [vr],
             types.kind(t) == "float", fn(f, "Get", t))
            for (f, vr), t, ix in zip(w.rec, w.rec_types, w.rec_index or [None] * len(w.rec))]
    steps = [(j, fmu, fn(j, "DoStep", ""), w.instances[j].fmi3) for j, fmu in enumerate(fmus)]

    def checked(fn, f: int, n: int, call: str, where: str, item: int, *args):
        call_record.note_step_call(f, call, n)
        try:
            return fn(*args)
        except FMICallException as e:
            raise _Stop(native.Failure(native.STATUS, f, n, call, where, item, int(e.status))) from None

    def copy(k: int, n: int) -> None:
        sf, get, svr, df, put, dvr, is_float, gname, sname = conns[k]
        v = checked(get, sf, n, gname, "connection", k, svr)
        if is_float and not math.isfinite(v[0]):
            raise _Stop(native.Failure(native.NON_FINITE, sf, n, gname, "connection", k))
        checked(put, df, n, sname, "connection", k, dvr, v)

    def sample(n: int, i: int, row: int) -> None:
        for k, (f, put, vr, conv, sname) in enumerate(sources):
            checked(put, f, n, sname, "source", k, vr, [conv(src_values[i, k])])
        for k in range(len(conns)):
            copy(k, n)
        if row >= 0:
            for k, (f, get, vr, is_float, gname) in enumerate(recs):
                value = out[row, k] = checked(get, f, n, gname, "record", k, vr)[0]
                if is_float and not math.isfinite(value):
                    raise _Stop(native.Failure(native.NON_FINITE, f, n, gname, "record", k))

    try:
        for i in range(n_steps):
            n = n0 + i
            t = sc.start_time + n * sc.step
            sample(n, i, n // sc.record_every if n % sc.record_every == 0 else -1)
            stop = -1
            for j, fmu, call, fmi3 in steps:
                if not jacobi and j > 0:
                    for k, c in enumerate(w.conns):
                        if c[2] == j:
                            copy(k, n)
                result = checked(fmu.doStep, j, n, call, "doStep", -1, t, sc.step)
                if fmi3 and result[1] and stop < 0:                  # terminateSimulation
                    stop = j
            if stop >= 0:
                sample(n + 1, i + 1, n // sc.record_every + 1)
                return native.Failure(TERMINATED, stop, n + 1, "fmi3DoStep", "doStep")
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
    """The recorded float variables of `rows` must be finite and within the divergence bound."""
    if all(t == "Real" for t in w.rec_types):
        block, names = rec[rows], w.record
    else:                                          # typed recording: only its float columns
        cols = w.float_rec
        block, names = rec[rows][:, cols].astype(np.float64), [w.record[k] for k in cols]
    bad = ~np.isfinite(block) | (np.abs(block) > sc.divergence_bound)
    if bad.any():
        r, k = np.argwhere(bad)[0]
        value = block[r, k]
        why = "non-finite" if not math.isfinite(value) else f"beyond the bound {sc.divergence_bound:g}"
        raise Diverged(f"{sc.name}: diverged: {names[k]} = {value:g} ({why}) at t = {times[rows][r]:.6g} s",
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
    return w.conn_names[k]


class Stopped(Exception):
    """An FMU ended the simulation (FMU-requested stop): `keep` rows are kept, the last at `time`."""

    def __init__(self, message: str, keep: int, time: float, sampled: bool):
        super().__init__(message)
        self.keep, self.time, self.sampled = keep, time, sampled      # sampled: the last row is at `time`


def _requested_stop(sc: Scenario, w: Wiring, failure: native.Failure) -> Stopped | None:
    """A chunk's Failure that is an FMU asking to end the run (fmi2Discard + fmi2Terminated, or FMI 3.0
    terminateSimulation) as a Stopped; None for any other failure."""
    every, name = sc.record_every, w.names[failure.fmu]
    if failure.kind == TERMINATED:                 # point failure.step was sampled into the next row
        t = sc.start_time + failure.step * sc.step
        return Stopped(f"stopped by {name} at t = {t:.6g} s", (failure.step - 1) // every + 2, t, True)
    if failure.kind == native.STATUS and failure.where == "doStep" and failure.status == FMI2_DISCARD:
        t_step = sc.start_time + failure.step * sc.step
        t = w.instances[failure.fmu].stop_time_fmi2(t_step)
        if t is not None:                          # rows of the points up to failure.step are kept
            return Stopped(f"stopped by {name} at t = {t:.6g} s", failure.step // every + 1, t, False)
    return None


def _columns(w: Wiring, rec: np.ndarray, keep: int | None = None) -> dict[str, np.ndarray]:
    """The recorded columns, each with the NumPy type of its FMI type (harness.types.dtype)."""
    if all(t == "Real" for t in w.rec_types):
        return {q: rec[:keep, k] for k, q in enumerate(w.record)}
    return {q: rec[:keep, k].astype(types.dtype(t)) for k, (q, t) in enumerate(zip(w.record, w.rec_types))}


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
    call_record.begin_run(list(sc.fmus), [str(s.path) for s in sc.fmus.values()], sc.start_time, sc.step)
    w = resolve(sc, pool)
    check_record_size(sc, len(w.rec))                       # before anything is allocated or initialized
    isolated = [n for n, i in zip(w.names, w.instances) if i.isolated]
    if engine == "native" and isolated:
        raise ScenarioError(f"{sc.name}: the native loop cannot step {', '.join(isolated)} (isolation = "
                            "\"process\"): use --engine auto or python")
    if engine == "auto":
        engine = "native" if native.available() and not isolated else "python"
    try:
        _initialize(sc, w)
    except FmuError as e:
        raise RunError(f"{sc.name}: initialization failed: {e}") from None
    N, every = sc.n_steps, sc.record_every
    n_rows = N // every + 1 + (1 if N % every else 0)
    times = sc.start_time + np.minimum(np.arange(n_rows) * every, N) * sc.step
    if engine == "native" and not w.native_types:
        engine = "python"                          # the typed Python loop runs Strings and FMI 3.0
    rec = np.full((n_rows, len(w.rec)), np.nan, dtype=np.float64 if w.native_types else object)
    loop = native.Loop(w, sc, rec) if engine == "native" else None
    start = time.perf_counter()
    timed = deadline is not None or progress
    bar = _progress_bar(sc, progress)
    n, m = 0, FIRST_CHUNK if timed else CHUNK
    diverged = stopped = None
    try:
        while n < N:
            m = min(m, N - n)
            t_start = time.perf_counter()
            final_row = n_rows - 1 if n + m == N else -1
            t_chunk = sc.start_time + np.arange(n, n + m + 1) * sc.step
            src = np.empty((m + 1, len(w.sources)), dtype=np.float64 if w.native_types else object)
            for k, (_, _, sig) in enumerate(w.sources):
                src[:, k] = sig(t_chunk)
            if loop is not None:
                failure = loop.run(sc.start_time, sc.step, n, m, src, final_row)
            else:
                failure = _python_chunk(sc, w, n, m, src, rec, final_row)
            if failure is not None:
                stopped = _requested_stop(sc, w, failure)
                if stopped is not None and stopped.sampled:
                    times[stopped.keep - 1] = stopped.time
                    failure = None
            try:
                if stopped is not None:
                    _check_divergence(sc, w, rec, slice(n // every, stopped.keep), times)
                    break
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
        return RunResult(sc.name, sc, times[:keep], _columns(w, rec, keep), wall,
                         engine, {"diverged": str(diverged), "diverged_at": float(times[diverged.row])})
    for inst in w.instances:
        try:
            inst.terminate()
        except FmuError:
            if stopped is None:                    # after a requested stop, fmiTerminate may be refused
                raise
    if stopped is not None:
        return RunResult(sc.name, sc, times[:stopped.keep], _columns(w, rec, stopped.keep), wall, engine,
                         {"stopped": str(stopped), "stopped_at": stopped.time})
    return RunResult(sc.name, sc, times, _columns(w, rec), wall, engine)
