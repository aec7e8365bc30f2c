"""Run a scenario's FMUs in other FMI importers: libcosim (libcosimpy) and fmpy.ssp.

Both couple like the harness's Jacobi order (every connection carries the value of the previous
communication point), with two differences documented in README.md: fmpy.ssp starts every connector at 0
and applies the connections only after the first step (the first step of a connected input sees 0, not the
output at t0), and it accumulates time (t += h) and labels each row with the start of the step whose end
values it holds.
"""
from __future__ import annotations

import os
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np
from fmpy import read_model_description

from .scenario import Scenario, split_name


def _variables(path: Path) -> dict:
    return {v.name: v for v in read_model_description(str(path)).modelVariables}


def libcosim_execution(sc: Scenario):
    """A libcosim execution of the scenario (parameters, constant sources as initial values, connections)."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(step_size=int(round(sc.step * 1e9)))
    index, variables = {}, {}
    for name, spec in sc.fmus.items():
        index[name] = ex.add_local_slave(CosimLocalSlave(fmu_path=str(spec.path), instance_name=name))
        variables[name] = _variables(spec.path)
        for p, value in spec.parameters.items():
            v = variables[name][p]
            setter = {"Real": ex.real_initial_value, "Integer": ex.integer_initial_value,
                      "Boolean": ex.boolean_initial_value}[v.type]
            setter(index[name], v.valueReference, value)
    for dst, src in sc.sources.items():
        if src["type"] != "constant":
            raise ValueError(f"libcosim runs support constant sources only, not {src['type']} for {dst}")
        inst, var = split_name(dst, sc.name)
        ex.real_initial_value(index[inst], variables[inst][var].valueReference, float(src["value"]))
    for c in sc.connections:
        (si, sv), (di, dv) = split_name(c.src, sc.name), split_name(c.dst, sc.name)
        ex.connect_real_variables(index[si], variables[si][sv].valueReference, index[di],
                                  variables[di][dv].valueReference)
    return ex, index, variables


def run_libcosim(sc: Scenario, record: list[str]) -> tuple[np.ndarray, dict[str, np.ndarray], float]:
    """Simulate with libcosim; returns (times, {qualified name: samples}, wall seconds of the run)."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimObserver import CosimObserver
    ex, index, variables = libcosim_execution(sc)
    obs = CosimObserver.create_time_series(buffer_size=sc.n_steps + 10)
    ex.add_observer(obs)
    refs = []
    for q in record:
        inst, var = split_name(q, sc.name)
        refs.append((q, index[inst], variables[inst][var].valueReference))
        obs.start_time_series(index[inst], variables[inst][var].valueReference, CosimVariableType.REAL)
    t0 = time.perf_counter()
    if not ex.simulate_until(target_time=int(round(sc.stop_time * 1e9))):
        raise RuntimeError("libcosim simulation failed")
    wall = time.perf_counter() - t0
    out, times = {}, None
    for q, i, vr in refs:
        t_ns, _steps, values = obs.time_series_real_samples(i, vr, from_step=0, sample_count=sc.n_steps + 1)
        out[q] = np.array(values)
        times = np.array(t_ns) * 1e-9
    return times, out, wall


def run_fmpy_ssp(ssp: Path, sc: Scenario) -> np.ndarray:
    """fmpy.ssp.simulate_ssp with the package's parameter set passed explicitly (fmpy does not apply
    the SSD's parameter bindings itself)."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssv
    with tempfile.TemporaryDirectory() as d:
        with zipfile.ZipFile(ssp) as z:
            z.extractall(d)
            ssv = next(n for n in z.namelist() if n.endswith(".ssv"))
        params = read_ssv(os.path.join(d, ssv))
    return simulate_ssp(str(ssp), start_time=sc.start_time, stop_time=sc.stop_time, step_size=sc.step,
                        parameter_set=params)
