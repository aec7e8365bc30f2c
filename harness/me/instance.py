"""An FMU instance of the harness (harness.fmu.Instance) whose `fmu` is a Model Exchange FMU stepped by
MeSlave: the master's loop uses it exactly as a Co-Simulation instance."""
from __future__ import annotations

from typing import Any

from fmpy.fmi2 import (FMU2Model, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.fmi3 import FMU3Model, fmi3LogMessageCallback
from fmpy import calloc, free

from ..fmu import Instance, Unpacked
from .slave import MeSlave

DEFAULT_METHOD = "cvode"


class MeInstance(Instance):
    """One ME instance (FMI 2.0 or 3.0) with its own logger, integrated by `method` ('cvode' or 'rk4';
    `step` for rk4, `tolerance` relative for cvode). Its `fmu` has the FMI 2.0 API for both versions
    (fmi3 = False: harness.types maps the FMI 3.0 type names onto it)."""

    fmi3 = False

    def __init__(self, unpacked: Unpacked, name: str, method: str = DEFAULT_METHOD, step: float | None = None,
                 tolerance: float | None = None, logging_on: bool = False):
        self.unpacked, self.name, self.md = unpacked, name, unpacked.md
        self.log: list[tuple[int, str]] = []
        self.categories: list[str] = []
        fmi3 = self.md.fmiVersion.startswith("3")
        cls = FMU3Model if fmi3 else FMU2Model
        model = cls(guid=self.md.guid, unzipDirectory=unpacked.dir,
                    modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName=name)

        def record(status: int, category: bytes | None, message: bytes) -> None:
            self.log.append((status, message.decode(errors="replace")))
            self.categories.append(category.decode(errors="replace") if category else "")

        if fmi3:        # fmpy's FMU3Model takes the message callback itself; one per instance, no global proxy
            self._cb = fmi3LogMessageCallback(lambda _env, status, category, message:
                                              record(status, category, message))
            model.instantiate(loggingOn=logging_on, logMessage=self._cb)
        else:           # as Instance: our own fmi2 callbacks, without fmpy's single global logger proxy
            self._cb = fmi2CallbackFunctions()
            self._cb.logger = fmi2CallbackLoggerTYPE(lambda _env, _name, status, category, message:
                                                     record(status, category, message))
            self._cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            self._cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            model.instantiate(callbacks=self._cb, loggingOn=logging_on)

        def note(status: int, message: str) -> None:
            self.log.append((status, message))
            self.categories.append("harness.me")

        self.fmu: Any = MeSlave(model, self.md, method, step, tolerance, note)
        self.used = False

    def raw(self, function: str, *args: Any) -> int:
        raise NotImplementedError(f"{self.name}: a Model Exchange instance has no Co-Simulation function "
                                  f"{function}")
