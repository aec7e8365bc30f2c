"""Test helpers: load our FMUs with fmpy, capture their log messages, address variables by name."""
from __future__ import annotations

import shutil
import tempfile
from ctypes import byref, c_void_p
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy import calloc, free
from fmpy.fmi1 import FMICallException
from fmpy.logging import addLoggerProxy

ROOT = Path(__file__).resolve().parents[1]
FMU_DIR = ROOT / "build" / "fmus"
_extracted: dict[str, tuple[str, Any]] = {}


def fmu_path(model: str) -> Path:
    """Path of a built FMU (make fmus builds them before the tests run)."""
    path = FMU_DIR / f"{model}.fmu"
    assert path.exists(), f"{path} is missing: run make fmus"
    return path


def unpacked(model: str) -> tuple[str, Any]:
    """Extract an FMU once per test session; returns (directory, model description)."""
    if model not in _extracted:
        path = fmu_path(model)
        _extracted[model] = (extract(str(path), tempfile.mkdtemp(prefix=model)), read_model_description(str(path)))
    return _extracted[model]


class Fmu:
    """One FMU instance driven through fmpy, with its log messages recorded in `log`."""

    def __init__(self, model: str, kind: str = "CS", name: str = "inst", logging_on: bool = True):
        directory, md = unpacked(model)
        self.md = md
        self.vars = {v.name: v for v in md.modelVariables}
        cls = FMU2Slave if kind == "CS" else FMU2Model
        self.fmu = cls(guid=md.guid, unzipDirectory=directory, modelIdentifier=model, instanceName=name)
        self.log: list[tuple[int, str]] = []

        def logger(_env, _name, status, _category, message):
            self.log.append((status, message.decode()))

        self._cb = fmi2CallbackFunctions()
        self._cb.logger = fmi2CallbackLoggerTYPE(logger)
        self._cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self._cb))
        self.fmu.instantiate(callbacks=self._cb, loggingOn=logging_on)

    def vr(self, name: str) -> int:
        return self.vars[name].valueReference

    def set(self, **values: float) -> None:
        for name, value in values.items():
            var = self.vars[name]
            if var.type == "Real":
                self.fmu.setReal([var.valueReference], [float(value)])
            elif var.type == "Integer":
                self.fmu.setInteger([var.valueReference], [int(value)])
            else:
                self.fmu.setBoolean([var.valueReference], [bool(value)])

    def get(self, name: str) -> float:
        var = self.vars[name]
        if var.type == "Real":
            return self.fmu.getReal([var.valueReference])[0]
        if var.type == "Integer":
            return self.fmu.getInteger([var.valueReference])[0]
        return self.fmu.getBoolean([var.valueReference])[0]

    def init(self, start: float = 0.0, **params: float) -> "Fmu":
        self.fmu.setupExperiment(startTime=start)
        self.set(**params)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        return self

    def raw(self, function: str, *args: Any) -> int:
        """Call an fmi2 function of the binary directly; raise FMICallException above fmi2Warning."""
        status = getattr(self.fmu.dll, function)(c_void_p(self.fmu.component), *args)
        if status > 1:
            raise FMICallException(function, status)
        return status

    def errors(self) -> list[str]:
        return [m for s, m in self.log if s >= 3]

    def free(self) -> None:
        self.fmu.freeInstance()


def run_cs(model: str, stop: float, h: float, outputs: list[str], inputs: dict | None = None,
           params: dict | None = None, start: float = 0.0) -> dict[str, np.ndarray]:
    """Co-simulate one FMU with fixed step h; inputs maps name -> function of t (held over each step).

    Returns arrays of the outputs at t = start + n h, n = 0..N (time kept as start + n h).
    """
    inst = Fmu(model).init(start, **(params or {}))
    n = int(round((stop - start) / h))
    res = {name: np.empty(n + 1) for name in outputs}
    res["time"] = start + np.arange(n + 1) * h
    for k in range(n + 1):
        t = start + k * h
        for name, f in (inputs or {}).items():
            inst.set(**{name: f(t)})
        for name in outputs:
            res[name][k] = inst.get(name)
        if k < n:
            inst.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    inst.free()
    return res


def cleanup() -> None:
    for directory, _ in _extracted.values():
        shutil.rmtree(directory, ignore_errors=True)


def closed_loop(controller: str, stop: float, h: float, yd=lambda t: 10.0, plant_params: dict | None = None,
                ctrl_params: dict | None = None, record: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """Minimal sampled-data loop: at t_n the controller reads y_meas(t_n) and yd(t_n), its u(t_n) is held
    over [t_n, t_n + h] at the plant input; both FMUs then step (Jacobi, no look-ahead).

    Returns time, y, u, the plant's x2, x3 and the controller outputs named in `record`.
    """
    plant = Fmu("GlueDosingPlant", name="plant").init(**(plant_params or {}))
    ctrl = Fmu(controller, name="controller")
    ctrl.fmu.setupExperiment(startTime=0.0)
    ctrl.set(**(ctrl_params or {}))
    ctrl.fmu.enterInitializationMode()
    ctrl.set(y=plant.get("y_meas"), yd=yd(0.0))
    ctrl.fmu.exitInitializationMode()
    n = int(round(stop / h))
    out = {k: np.empty(n + 1) for k in ("y", "u", "x2", "x3", *record)}
    p_vr = [plant.vr(k) for k in ("y", "x2", "x3", "y_meas")]
    c_in, c_u, c_rec = [ctrl.vr("y"), ctrl.vr("yd")], [ctrl.vr("u")], [ctrl.vr(k) for k in record]
    u_vr = [plant.vr("u")]
    for k in range(n + 1):
        t = k * h
        y, x2, x3, y_meas = plant.fmu.getReal(p_vr)
        ctrl.fmu.setReal(c_in, [y_meas, yd(t)])
        u = ctrl.fmu.getReal(c_u)[0]
        plant.fmu.setReal(u_vr, [u])
        out["y"][k], out["u"][k], out["x2"][k], out["x3"][k] = y, u, x2, x3
        for name, value in zip(record, ctrl.fmu.getReal(c_rec) if record else []):
            out[name][k] = value
        if k < n:
            plant.fmu.doStep(t, h)
            ctrl.fmu.doStep(t, h)
    out["time"] = np.arange(n + 1) * h
    plant.free()
    ctrl.free()
    return out
