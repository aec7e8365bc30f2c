"""A Model Exchange FMU (FMI 2.0 or 3.0) that the master steps like a Co-Simulation slave.

`MeSlave` has the calls of fmpy's FMU2Slave that the master uses (setupExperiment, enter/exit
initialization mode, set/get by value reference, doStep, getBooleanStatus, terminate, reset, freeInstance)
and integrates the model itself over each communication step [t, t + H]:
- inputs are held over the step (the values the master set at t); a changed input restarts the integrator
  (the right-hand side is discontinuous there);
- time events (nextEventTime of the last event update) end an integration interval exactly at that time;
- state events (an event indicator changes sign) are located by the integrator (CVode's root finding, or
  bisection for rk4); step events come from fmi2/3CompletedIntegratorStep;
- at every event: event mode, discrete-state updates until newDiscreteStatesNeeded is false (event
  iteration), continuous-time mode, integrator restarted;
- terminateSimulation from the FMU: the step returns Discard and getBooleanStatus(fmi2Terminated) is true,
  as a Co-Simulation FMU that ends the simulation would report it.
Errors keep fmpy's convention (FMICallException with the function and status), with a logged message.
"""
from __future__ import annotations

import math
from typing import Any, Callable

from fmpy.fmi1 import FMICallException

from . import solvers
from .model import MeModel

FMI2_LAST_SUCCESSFUL_TIME, FMI2_TERMINATED = 2, 3          # fmi2StatusKind
MAX_EVENTS_PER_STEP = 10_000   # events in one communication step before the step is refused (a chattering model)
_FMI3 = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}


class MeSlave:
    """Co-Simulation calls on top of one ME instance; `note(status, message)` logs to the instance's log."""

    def __init__(self, fmu: Any, md: Any, method: str, step: float | None, tolerance: float | None,
                 note: Callable[[int, str], None]):
        self.model = MeModel(fmu, md)
        self.fmu, self.md, self.fmi3 = fmu, md, self.model.fmi3
        self.method, self.step, self.note = method, step, note
        exp = md.defaultExperiment
        self.tolerance = tolerance if tolerance is not None else (
            float(exp.tolerance) if exp is not None and exp.tolerance is not None else 1e-5)  # as fmpy
        self._inputs = {v.valueReference for v in md.modelVariables if v.causality == "input"}
        self._vr_types = {v.valueReference: v.type for v in md.modelVariables}
        self._clear()

    def _clear(self) -> None:
        self.start, self.stop = 0.0, None
        self.time = 0.0
        self.integrator: solvers.FixedRk4 | solvers.Cvode | None = None
        self.next_event: float | None = None
        self.terminated = False
        self._held: dict[int, Any] = {}
        self.events: list[tuple[float, str]] = []          # (time, 'time' | 'state' | 'step') of every event
        self._restart = False

    # -- set-up and initialization ------------------------------------------------------------------
    def setupExperiment(self, tolerance: float | None = None, startTime: float = 0.0,
                        stopTime: float | None = None) -> None:
        self.start, self.stop = float(startTime), stopTime
        if not self.fmi3:
            self.fmu.setupExperiment(tolerance=self.tolerance, startTime=startTime, stopTime=stopTime)

    def enterInitializationMode(self) -> None:
        if self.fmi3:
            self.fmu.enterInitializationMode(tolerance=self.tolerance, startTime=self.start, stopTime=self.stop)
        else:
            self.fmu.enterInitializationMode()

    def exitInitializationMode(self) -> None:
        """Leave initialization, run the initial event iteration, start the integrator."""
        self.fmu.exitInitializationMode()                   # the FMU is now in event mode
        try:
            terminate, _, self.next_event = self.model.discrete_updates()
        except RuntimeError as e:
            self._fail("fmi2ExitInitializationMode", f"initial event iteration: {e}")
        if terminate:
            self._fail("fmi2ExitInitializationMode", "the FMU requested termination in its initial event update")
        self.fmu.enterContinuousTimeMode()
        self.time = self.start
        try:
            self.integrator = solvers.make(self.method, self.model, self.start, self.stop, self.step,
                                           self.tolerance)
        except (ValueError, RuntimeError) as e:
            self._fail("fmi2ExitInitializationMode", str(e))

    # -- values -----------------------------------------------------------------------------------
    def _type(self, fmi2_type: str, vr: Any) -> str:
        """The fmpy type name of a call: the FMI 2.0 one, or for FMI 3.0 the declared type of the (first) value
        reference (an Enumeration is read and set as Int64)."""
        if not self.fmi3:
            return fmi2_type
        t = self._vr_types.get(vr[0], _FMI3[fmi2_type]) if len(vr) else _FMI3[fmi2_type]
        return "Int64" if t == "Enumeration" else t

    def _setter(self, fmi2_type: str, vr: Any) -> Callable:
        return getattr(self.fmu, "set" + self._type(fmi2_type, vr))

    def _getter(self, fmi2_type: str, vr: Any) -> Callable:
        return getattr(self.fmu, "get" + self._type(fmi2_type, vr))

    def _set(self, fmi2_type: str, vr: Any, values: Any) -> None:
        if self.integrator is not None and len(vr) == 1 and vr[0] in self._inputs:
            # an input between steps: the same value again changes nothing; a changed one restarts the
            # integrator (the right-hand side jumps there)
            if self._held.get(vr[0]) == values[0]:
                return
            self._held[vr[0]] = values[0]
            self._restart = True
        elif self.integrator is not None:
            self._held.clear()
            self._restart = True
        self._setter(fmi2_type, vr)(vr, values)

    def setReal(self, vr: Any, values: Any) -> None:
        self._set("Real", vr, values)

    def setInteger(self, vr: Any, values: Any) -> None:
        self._set("Integer", vr, values)

    def setBoolean(self, vr: Any, values: Any) -> None:
        self._set("Boolean", vr, values)

    def setString(self, vr: Any, values: Any) -> None:
        self._set("String", vr, values)

    def getReal(self, vr: Any) -> list:
        return self._getter("Real", vr)(vr)

    def getInteger(self, vr: Any) -> list:
        return self._getter("Integer", vr)(vr)

    def getBoolean(self, vr: Any) -> list:
        return self._getter("Boolean", vr)(vr)

    def getString(self, vr: Any) -> list:
        return self._getter("String", vr)(vr)

    # -- stepping ---------------------------------------------------------------------------------
    def _fail(self, function: str, message: str, status: int = 3) -> None:
        self.note(status, message)
        raise FMICallException(function, status)

    def doStep(self, currentCommunicationPoint: float, communicationStepSize: float,
               noSetFMUStatePriorToCurrentPoint: bool = True) -> int:
        """Integrate from the communication point t to t + H (events handled inside); 0 (fmi2OK)."""
        t, h = float(currentCommunicationPoint), float(communicationStepSize)
        if self.integrator is None or self.terminated:
            self._fail("fmi2DoStep", "doStep: the instance is not initialized" if not self.terminated
                       else "doStep: the FMU has requested termination")
        if not (math.isfinite(h) and h > 0):
            self._fail("fmi2DoStep", f"doStep: communicationStepSize = {h!r} must be finite and > 0")
        if not math.isfinite(t) or abs(t - self.time) > 1e-9 * max(1.0, abs(self.time)):
            self._fail("fmi2DoStep", f"doStep: currentCommunicationPoint = {t!r} does not match the FMU time "
                                     f"{self.time!r}")
        t_end = t + h
        eps = 1e-12 * max(1.0, abs(t_end))
        if self._restart:
            self.integrator.reset(self.time)
            self._restart = False
        try:
            for _ in range(MAX_EVENTS_PER_STEP):
                timed = self.next_event is not None and self.next_event <= t_end + eps
                target = max(self.time, min(self.next_event, t_end)) if timed else t_end
                reached, event = (self.integrator.advance(self.time, target) if target > self.time
                                  else (self.time, None))
                self.time = reached
                if event == solvers.TERMINATE:
                    return self._terminate_requested()
                if event is None and timed and reached >= target:
                    event = "time"
                if event is None:
                    if reached >= t_end:
                        break
                    continue
                self.events.append((self.time, event))
                terminate, _, self.next_event = self.model.event_iteration()
                if terminate:
                    return self._terminate_requested()
                self.integrator.reset(self.time)
            else:
                self._fail("fmi2DoStep", f"doStep: more than {MAX_EVENTS_PER_STEP} events between t = {t!r} "
                                         f"and {t_end!r}")
        except RuntimeError as e:                          # CVode failure or a non-converging event iteration
            self._fail("fmi2DoStep", f"doStep at t = {self.time!r}: {e}")
        if self.time != t_end:                             # CVode may stop a rounding short of t_end
            self.time = t_end
            self.model.set_time(t_end)
        return 0

    def _terminate_requested(self) -> int:
        self.terminated = True
        self._fail("fmi2DoStep", f"the FMU requested termination at t = {self.time!r}", status=2)
        return 2

    def getBooleanStatus(self, kind: int) -> bool:
        if kind != FMI2_TERMINATED:
            self._fail("fmi2GetBooleanStatus", f"status kind {kind} not available", status=2)
        return self.terminated

    def getRealStatus(self, kind: int) -> float:
        """fmi2LastSuccessfulTime: the time the FMU has reached."""
        if kind != FMI2_LAST_SUCCESSFUL_TIME:
            self._fail("fmi2GetRealStatus", f"status kind {kind} not available", status=2)
        return self.time

    # -- the end ----------------------------------------------------------------------------------
    def terminate(self) -> None:
        self.fmu.terminate()

    def reset(self) -> None:
        self.fmu.reset()
        self._clear()

    def freeInstance(self) -> None:
        self.integrator = None                             # CVode memory first (it holds callbacks)
        self.fmu.freeInstance()
