"""One FMU instance in a process of its own (`isolation = "process"` in a scenario, `--isolate`).

`RemoteSlave` stands in for fmpy's FMU2Slave inside `harness.fmu.Instance`: every method call travels to
a server process (a `harness.isolation.runner` child) that holds the real instance, and the FMU's log
messages come back with each answer. A crash or abort inside the FMU ends the server only: the call
raises `Crashed` naming the instance, its file, the FMI function and the FMU's time; the caller's process
and every other instance live on. The master steps such instances in its Python loop (the native loop
calls function pointers of this process). Cost: one pipe round trip per FMI call (`make bench`).
"""
from __future__ import annotations

import os
from typing import Any

from fmpy import calloc, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

from ..fmu import Instance
from . import record
from .runner import Crashed, Runner

# ---- the server side (runs in the child) ------------------------------------------------------------------

_slave: Any = None
_name = ""
_log: list[tuple[int, str, str]] = []
_callbacks: Any = None
_fmi3 = False


def open_instance(unzip_dir: str, guid: str, identifier: str, name: str, file: str, kind: str,
                  logging_on: bool, fmi3: bool = False) -> list[tuple[int, str, str]]:
    """Instantiate the FMU in this (server) process; returns the messages it logged."""
    global _slave, _name, _callbacks, _fmi3
    _name, _fmi3 = name, fmi3
    record.begin_run([name], [file], 0.0, 0.0)

    def log(status: int, category: bytes | None, message: bytes | None) -> None:
        _log.append((status, (message or b"").decode(errors="replace"),
                     category.decode(errors="replace") if category else ""))

    if fmi3:
        from fmpy.fmi3 import FMU3Slave
        _slave = FMU3Slave(guid=guid, unzipDirectory=unzip_dir, modelIdentifier=identifier, instanceName=name)
        record.note_call(name, "fmi3InstantiateCoSimulation")
        _slave.instantiate(loggingOn=logging_on, logMessage=lambda _env, status, category, message:
                           log(status, category, message))
        return _drain()

    def logger(_env, _inst, status, category, message):
        log(status, category, message)

    _callbacks = fmi2CallbackFunctions()
    _callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    _callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    _callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    cls = FMU2Slave if kind == "CS" else FMU2Model
    _slave = cls(guid=guid, unzipDirectory=unzip_dir, modelIdentifier=identifier, instanceName=name)
    record.note_call(name, "fmi2Instantiate")
    _slave.instantiate(callbacks=_callbacks, loggingOn=logging_on)
    return _drain()


def _drain() -> list[tuple[int, str, str]]:
    out = list(_log)
    _log.clear()
    return out


def invoke(method: str, args: tuple) -> tuple[str, Any, list[tuple[int, str, str]]]:
    """slave.method(*args): ('ok', result, log) or ('fmi', (function, status), log) for a refused call."""
    record.note_call(_name, fmi_name(method, _fmi3))
    try:
        return "ok", getattr(_slave, method)(*args), _drain()
    except FMICallException as e:
        return "fmi", (e.function, e.status), _drain()


def fmi_name(method: str, fmi3: bool = False) -> str:
    """fmpy's method name as the FMI function: doStep -> fmi2DoStep (fmi3DoStep)."""
    return f"fmi{3 if fmi3 else 2}" + method[:1].upper() + method[1:]


# ---- the caller's side ------------------------------------------------------------------------------------

class RemoteSlave:
    """fmpy FMU2Slave's methods, forwarded to an instance in a server process; `sink(log)` receives each
    call's log messages. Knows the FMU's time (setupExperiment, doStep) to name it when the server dies."""

    def __init__(self, unzip_dir: str, guid: str, identifier: str, name: str, file: str, kind: str,
                 logging_on: bool, sink, fmi3: bool = False):
        self._runner = Runner(env={"HARNESS_DIE_WITH_PARENT": "1"})
        self._who = f"{name} ({os.path.basename(file)})"
        self._sink = sink
        self._time = 0.0
        self._closed = False
        self._fmi3 = fmi3
        self._sink(self._call("harness.isolation.remote:open_instance", fmi_name("instantiate", fmi3),
                              unzip_dir, guid, identifier, name, file, kind, logging_on, fmi3))

    def _call(self, function: str, fmi: str, *args: Any) -> Any:
        try:
            return self._runner.call(function, *args)
        except Crashed as e:
            self._closed = True
            at = "" if fmi.endswith(("Instantiate", "FreeInstance")) else f" at t = {self._time:.6g} s"
            raise Crashed(f"{self._who} crashed with {e.signal} in {fmi}{at}", e.signal,
                          f"{self._who} in {fmi}{at}") from None

    def _invoke(self, method: str, *args: Any) -> Any:
        if self._closed:
            raise Crashed(f"{self._who}: its process has ended", "", None)
        if method == "doStep":
            self._time = float(args[0])
        status, value, log = self._call("harness.isolation.remote:invoke", fmi_name(method, self._fmi3), method,
                                        args)
        self._sink(log)
        if status == "fmi":
            raise FMICallException(*value)
        if method == "doStep":
            self._time = float(args[0]) + float(args[1])
        elif method == "setupExperiment" or (method == "enterInitializationMode" and self._fmi3):
            self._time = float(args[1]) if len(args) > 1 and args[1] is not None else 0.0
        return value

    def __getattr__(self, method: str):
        if method.startswith("_") or method in ("dll", "component"):
            raise AttributeError(method)          # no function pointers of this process: the Python loop steps it
        return lambda *args: self._invoke(method, *args)

    def freeInstance(self) -> None:
        """Free the instance and end its server process."""
        if not self._closed:
            try:
                self._invoke("freeInstance")
            except (Crashed, FMICallException):
                pass
        self._closed = True
        self._runner.close()



class RemoteInstance(Instance):
    """A harness.fmu.Instance whose FMU runs in a server process (RemoteSlave)."""
    isolated = True

    def _open(self, identifier: str, kind: str, logging_on: bool) -> Any:
        def sink(entries: list[tuple[int, str, str]]) -> None:
            for status, message, category in entries:
                self.log.append((status, message))
                self.categories.append(category)
        return RemoteSlave(self.unpacked.dir, self.md.guid, identifier, self.name, str(self.unpacked.path), kind,
                           logging_on, sink, self.fmi3)
