"""Test helpers: our FMUs through the harness loader, and minimal fmpy stepping loops."""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np

import pytest
from fmpy.fmi1 import FMICallException

from ctypes import c_void_p

from fmpy.fmi2 import FMU2Model, FMU2Slave

from harness.core.errors import FmuError
from harness.slaves import Slave, Unpacked
from harness.slaves.values import Fmi2Access, instantiate2

ROOT = Path(__file__).resolve().parents[1]


def scenario_variant(scenario: str, name: str) -> tuple[dict, dict]:
    """(plant parameters, controller parameters) of a shipped scenario's variant (scenarios/<scenario>)."""
    doc = tomllib.loads((ROOT / "scenarios" / scenario).read_text())
    variant = next(v for v in doc["variants"] if v["name"] == name)
    return dict(doc["fmus"]["plant"].get("parameters", {})), dict(variant["fmus"]["controller"]["parameters"])
FMU_DIR = ROOT / "build" / "fmus"
FMU3_DIR = FMU_DIR / "fmi3"          # the FMI 3.0 FMUs of the same models (make fmus)
_unpacked: dict[str, Unpacked] = {}


def built_models() -> list[str]:
    """Model identifiers discovered by the build (build/models.txt, written by `make fmus`)."""
    listing = ROOT / "build" / "models.txt"
    assert listing.exists(), f"{listing} is missing: run make fmus"
    return [line.split()[0] for line in listing.read_text().splitlines() if line.strip()]


MODELS = built_models()


def fmu_path(model: str, fmi: int = 2) -> Path:
    """Path of a built FMU, FMI 2.0 or (fmi=3) FMI 3.0 (make fmus builds them before the tests run)."""
    path = (FMU3_DIR if fmi == 3 else FMU_DIR) / f"{model}.fmu"
    assert path.exists(), f"{path} is missing: run make fmus"
    return path


def unpacked(model: str) -> Unpacked:
    """An FMU extracted once per test session."""
    if model not in _unpacked:
        _unpacked[model] = Unpacked(fmu_path(model))
    return _unpacked[model]


class Fmu(Fmi2Access, Slave):
    """An FMI 2.0 instance of one of our FMUs (fmpy's FMU2Slave, or FMU2Model for kind "ME", in `fmu`), debug
    logging on, with our per-instance logger and a one-call initialization."""

    def __init__(self, model: str, kind: str = "CS", name: str = "inst", logging_on: bool = True):
        un = unpacked(model)
        super().__init__(un, name)
        md = un.md
        self.fmu = instantiate2(FMU2Slave if kind == "CS" else FMU2Model, un.dir, md,
                                (md.coSimulation if kind == "CS" else md.modelExchange).modelIdentifier, name,
                                logging_on, self.note)
        self._cb = self.fmu._harness_callbacks                 # to instantiate the same binary again

    def raw(self, function: str, *args: Any) -> int:
        """Call an fmi2 function of the binary directly; raise FMICallException above fmi2Warning."""
        status = getattr(self.fmu.dll, function)(c_void_p(self.fmu.component), *args)
        if status > 1:
            raise FMICallException(function, status)
        return status

    def free(self) -> None:
        self.fmu.freeInstance()

    def init(self, start: float = 0.0, **params: Any) -> "Fmu":
        self.fmu.setupExperiment(startTime=start)
        self.set(**params)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        return self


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
    for u in _unpacked.values():
        u.cleanup()


def initialized_controller(model: str, params: dict, y: float, yd: float, name: str = "controller") -> "Fmu":
    """A controller FMU instance through initialization at t = 0 with `params` and the inputs y, yd."""
    ctrl = Fmu(model, name=name)
    ctrl.fmu.setupExperiment(startTime=0.0)
    ctrl.set(**params)
    ctrl.fmu.enterInitializationMode()
    ctrl.set(y=y, yd=yd)
    ctrl.fmu.exitInitializationMode()
    return ctrl


def closed_loop(controller: str, stop: float, h: float, yd=lambda t: 10.0, plant_params: dict | None = None,
                ctrl_params: dict | None = None, record: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """Minimal sampled-data loop: at t_n the controller reads y_meas(t_n) and yd(t_n), its u(t_n) is held
    over [t_n, t_n + h] at the plant input; both FMUs then step (Jacobi, no look-ahead).

    Returns time, y, u, the plant's x2, x3 and the controller outputs named in `record`.
    """
    plant = Fmu("GlueDosingPlant", name="plant").init(**(plant_params or {}))
    ctrl = initialized_controller(controller, ctrl_params or {}, plant.get("y_meas"), yd(0.0))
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


def expect_error(inst: Slave, call, *words: str) -> None:
    """call() must fail with fmi2Error and log an error message containing every word."""
    before = len(inst.log)
    with pytest.raises((FMICallException, FmuError)) as e:
        call()
    assert e.value.status == 3
    messages = " ".join(m for s, m in inst.log[before:] if s >= 3)
    for w in words:
        assert w in messages, (w, messages)


def expect_refused_at_initialization(model: str, params: dict, *words: str) -> None:
    """An instance of `model` given `params` must refuse fmi2ExitInitializationMode with every word logged."""
    inst = Fmu(model)
    inst.fmu.setupExperiment(startTime=0.0)
    inst.set(**params)
    inst.fmu.enterInitializationMode()
    expect_error(inst, inst.fmu.exitInitializationMode, *words)
    inst.free()
