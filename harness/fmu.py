"""Loading FMI 2.0 and 3.0 Co-Simulation FMUs with fmpy: check the archive, extract once (harness.archives),
capture the FMU's log, get/set every scalar type (harness.types) by name or value reference."""
from __future__ import annotations

import shutil
from ctypes import c_void_p
from functools import partial
from pathlib import Path
from typing import Any

from fmpy import calloc, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

from . import archives, types
from .errors import FmuError, ScenarioError
from .isolation import record
from .suggest import hint, path_hint

FMI2_DISCARD, FATAL = 2, 4                                  # fmi2Status/fmi3Status values
FMI2_LAST_SUCCESSFUL_TIME, FMI2_TERMINATED = 2, 3          # fmi2StatusKind
_embedded_python: set[str] = set()     # FMUs instantiated in this process that embed Python (see below)


def embedded_python_loaded() -> bool:
    """Has this process instantiated an FMU that runs Python in-process (pythonfmu, pythonfmu3: the archive
    has resources/slavemodule.txt)? Their binaries cannot be unloaded (C++ unique symbols), and at process exit
    their destructor finalizePythonInterpreter reads an instance that their static destructors freed just
    before (valgrind: invalid read in pythonfmu 0.7.0), which aborts the process now and then after everything
    was written; `python -m harness` then ends with os._exit (harness/__main__.py)."""
    return bool(_embedded_python)


def read_description(path: Path) -> Any:
    """The model description of the FMU `path`, read from the checked archive without extracting it."""
    if not path.is_file():
        raise ScenarioError(f"{path}: " + ("is a folder, not an .fmu file" if path.is_dir() else
                                           f"FMU file not found{path_hint(path)}"))
    infos = {i.filename: i for i in archives.check_archive(path)}
    md_info = infos.get("modelDescription.xml")
    if md_info is None:
        raise ScenarioError(f"{path}: not an FMU (no modelDescription.xml)")
    if md_info.file_size > archives.MAX_XML_BYTES:
        raise ScenarioError(f"{path}: modelDescription.xml is {md_info.file_size} bytes, more than "
                            f"{archives.MAX_XML_BYTES}")
    try:
        return read_model_description(str(path), validate=False)
    except Exception as e:                           # fmpy raises plain exceptions for bad archives
        raise ScenarioError(f"{path}: not a readable FMU ({' '.join(str(e).split())})") from None


class Unpacked:
    """An FMU archive, checked and its model description read; extracted once, when the first instance is
    made (reading variables needs no extraction)."""

    def __init__(self, path: Path):
        self.md = read_description(path)
        if self.md.fmiVersion not in ("2.0", "3.0"):
            raise ScenarioError(f"{path}: FMI {self.md.fmiVersion} FMU; the harness runs FMI 2.0 and 3.0")
        self.fmi3 = self.md.fmiVersion == "3.0"
        self.path = path
        self._dir: str | None = None
        self.variables = {v.name: v for v in self.md.modelVariables}

    def variable(self, name: str, where: str) -> Any:
        """The model variable `name`, or a ScenarioError naming it and the FMU."""
        try:
            return self.variables[name]
        except KeyError:
            raise ScenarioError(f"{where}: {self.md.modelName} has no variable '{name}'"
                                f"{hint(name, self.variables)}") from None

    @property
    def dir(self) -> str:
        """The folder the archive is extracted to (extracted safely on first use)."""
        if self._dir is None:
            self._dir = str(archives.extract(self.path, prefix="harness-fmu-"))
        return self._dir

    def cleanup(self) -> None:
        if self._dir is not None:
            shutil.rmtree(self._dir, ignore_errors=True)
            self._dir = None


class Instance:
    """One instance of an FMU (Co-Simulation, or FMI 2.0 Model Exchange for tests), with its log in `log`."""

    fmi3 = False                 # an FMI 3.0 FMU (fmpy's FMU3Slave); else its `fmu` has fmpy's FMI 2.0 API
    fatal = False                # a call returned fmi2Fatal/fmi3Fatal: no further call to the FMU (FMI 2.0 2.1.3)

    isolated = False                                       # True: the FMU runs in a process of its own

    def __init__(self, unpacked: Unpacked, name: str, kind: str = "CS", logging_on: bool = False):
        self.unpacked, self.name, self.md = unpacked, name, unpacked.md
        self.fmi3 = unpacked.fmi3
        self.log: list[tuple[int, str]] = []
        self.categories: list[str] = []                    # log category of each entry of self.log
        self.used = False
        if (Path(unpacked.dir) / "resources" / "slavemodule.txt").is_file():
            _embedded_python.add(str(unpacked.path))
        identifier = (self.md.coSimulation if kind == "CS" else self.md.modelExchange).modelIdentifier
        self.fmu = self._open(identifier, kind, logging_on)

    def _open(self, identifier: str, kind: str, logging_on: bool) -> Any:
        """The fmpy instance, instantiated with this object's logger."""
        record.note_call(self.name, f"fmi{3 if self.fmi3 else 2}Instantiate")
        if self.fmi3:
            return self._open_fmi3(identifier, logging_on)
        cls = FMU2Slave if kind == "CS" else FMU2Model
        fmu = cls(guid=self.md.guid, unzipDirectory=self.unpacked.dir, modelIdentifier=identifier,
                  instanceName=self.name)

        def logger(_env, _name, status, category, message):
            self.log.append((status, message.decode(errors="replace")))
            self.categories.append(category.decode(errors="replace") if category else "")

        # Our own logger per instance, without fmpy's addLoggerProxy: that proxy keeps ONE global target, so
        # with several instances every message goes to the last registered logger, and to freed memory once
        # that instance is gone. Without it, messages are received unformatted (a printf-style message of a
        # third-party FMU shows its format string); ours are formatted in the FMU.
        self._cb = fmi2CallbackFunctions()
        self._cb.logger = fmi2CallbackLoggerTYPE(logger)
        self._cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        fmu.instantiate(callbacks=self._cb, loggingOn=logging_on)
        return fmu

    def _open_fmi3(self, identifier: str, logging_on: bool) -> Any:
        from fmpy.fmi3 import FMU3Slave

        def logger(_env, status, category, message):
            self.log.append((status, (message or b"").decode(errors="replace")))
            self.categories.append(category.decode(errors="replace") if category else "")
        fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.unpacked.dir, modelIdentifier=identifier,
                        instanceName=self.name)
        fmu.instantiate(loggingOn=logging_on, logMessage=logger)
        return fmu

    # the calls that differ between FMI 2.0 and 3.0
    def setup(self, start: float, stop: float) -> None:
        """fmi2SetupExperiment (FMI 2.0; FMI 3.0 gives the times to enter_initialization)."""
        self._times = (start, stop)
        if not self.fmi3:
            self.call("fmi2SetupExperiment", self.fmu.setupExperiment, None, start, stop)

    def enter_initialization(self) -> None:
        if self.fmi3:
            self.call("fmi3EnterInitializationMode", self.fmu.enterInitializationMode, None, *self._times)
        else:
            self.call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)

    def exit_initialization(self) -> None:
        self.call(f"fmi{3 if self.fmi3 else 2}ExitInitializationMode", self.fmu.exitInitializationMode)

    def terminate(self) -> None:
        self.call(f"fmi{3 if self.fmi3 else 2}Terminate", self.fmu.terminate)

    def stop_time_fmi2(self, t_step: float) -> float | None:
        """After fmi2DoStep returned fmi2Discard: the time the FMU reached if it asks to end the simulation
        (fmi2Terminated true; fmi2LastSuccessfulTime, else `t_step`), else None."""
        try:
            if not self.fmu.getBooleanStatus(FMI2_TERMINATED):
                return None
        except (FMICallException, AttributeError):     # AttributeError: an adapter without the status call
            return None
        try:
            return float(self.fmu.getRealStatus(FMI2_LAST_SUCCESSFUL_TIME))
        except FMICallException:
            return t_step

    def getter(self, type_name: str):
        """The fmpy function reading a list of value references of FMI type `type_name` as Python values."""
        return types.getter(self.fmu, type_name, self.fmi3)

    def setter(self, type_name: str):
        """The fmpy function setting a list of value references of FMI type `type_name` from Python values."""
        return types.setter(self.fmu, type_name, self.fmi3)

    @property
    def vars(self) -> dict[str, Any]:
        return self.unpacked.variables

    def vr(self, name: str) -> int:
        return self.vars[name].valueReference

    def last_error(self) -> str:
        """The last message logged with status Discard or worse."""
        errors = [m for s, m in self.log if s >= 2]
        return errors[-1] if errors else "no message logged"

    def last_error_category(self) -> str:
        """The log category of the last message logged with status Discard or worse ('' if none)."""
        cats = [c for (s, _), c in zip(self.log, self.categories) if s >= 2]
        return cats[-1] if cats else ""

    def call(self, what: str, fn, *args):
        """Run an fmpy call; an FMI error becomes FmuError naming this instance and its log message."""
        record.note_call(self.name, what)
        try:
            return fn(*args)
        except FMICallException as e:
            self.fatal = self.fatal or e.status == FATAL
            raise FmuError(f"{self.name}: {what} failed ({e.function} returned status {e.status}): "
                           f"{self.last_error()}", e.status) from None

    def set(self, **values: Any) -> None:
        """Set variables by name with the set function of their type (an enumeration also by item name)."""
        for name, value in values.items():
            var = self.vars[name]
            value = types.start_value(var, value)
            self.call(f"setting {name} = {value!r}", self.setter(var.type), [var.valueReference], [value])

    def get(self, name: str) -> Any:
        var = self.vars[name]
        return self.call(f"reading {name}", self.getter(var.type), [var.valueReference])[0]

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


def interface_of(unpacked: Unpacked, interface: str | None) -> str:
    """The interface an FMU runs through: the requested one, else CS when it has it, else ME."""
    return interface or ("cs" if unpacked.md.coSimulation is not None else "me")


def check_interface(unpacked: Unpacked, interface: str | None, where: str) -> None:
    """Can the FMU run through `interface` ('cs', 'me' through the Model Exchange adapter, None: CS if it
    has it, else ME)? One-line ScenarioError if not."""
    interface = interface_of(unpacked, interface)
    if interface == "me":
        _me_adapter(unpacked, where)
        if unpacked.md.modelExchange is None:
            raise ScenarioError(f"{where}: {unpacked.path.name} has no Model Exchange interface")
    elif unpacked.md.coSimulation is None:
        raise ScenarioError(f"{where}: {unpacked.path.name} has no Co-Simulation interface (a Model Exchange-only "
                            "FMU needs interface = \"me\")")


def _me_adapter(unpacked: Unpacked, where: str):
    """The single hook of the Model Exchange adapter: harness.me.instance.MeInstance(unpacked, name), an
    Instance whose `fmu` steps the ME FMU like an FMI 2.0 slave (doStep, get/set by FMI 2.0 function names)."""
    try:
        from .me.instance import MeInstance        # noqa: PLC0415 - optional, another part of the harness
    except ImportError:
        raise ScenarioError(f"{where}: interface = \"me\": the Model Exchange adapter (harness/me) is not part "
                            "of this harness yet") from None
    return MeInstance


class Pool:
    """FMUs extracted once and instances reused across runs (reset between them)."""

    def __init__(self) -> None:
        self._unpacked: dict[Path, Unpacked] = {}
        self._instances: dict[tuple[Path, str, str, str, tuple], Instance] = {}

    def unpacked(self, path: Path) -> Unpacked:
        if path not in self._unpacked:
            self._unpacked[path] = Unpacked(path)
        return self._unpacked[path]

    def instance(self, path: Path, name: str, interface: str | None = None, isolation: str = "none",
                 integrator: dict | None = None) -> Instance:
        """A fresh-state instance: new, or an earlier one after fmi2Reset; interface 'me' through the Model
        Exchange adapter (check_interface; None: CS if the FMU has it), integrated by `integrator` (method,
        step, tolerance: harness.me); isolation 'process': a Co-Simulation instance in a process of its own
        (harness.isolation.remote)."""
        un = self.unpacked(path)
        interface = interface_of(un, interface)
        key = (path, name, interface, isolation, tuple(sorted((integrator or {}).items())))
        inst = self._instances.get(key)
        if any(i.fatal for (p, *_), i in self._instances.items() if p == path):
            raise FmuError(f"{path.name}: an earlier call returned fmiFatal; no FMU of it may be called again "
                           "in this process", FATAL)
        if inst is None:
            check_interface(un, interface, str(path))
            if isolation == "process":
                if interface != "cs":
                    raise ScenarioError(f"{path}: isolation = \"process\" takes a Co-Simulation instance "
                                        "(interface = \"cs\"), not Model Exchange")
                from .isolation.remote import RemoteInstance
                make = RemoteInstance
            else:
                make = (Instance if interface == "cs"
                        else partial(_me_adapter(un, str(path)), **(integrator or {})))
            inst = self._instances[key] = make(un, name)
        elif inst.used:
            inst.log.clear()
            inst.categories.clear()
            inst.call("fmi3Reset" if inst.fmi3 else "fmi2Reset", inst.fmu.reset)
        inst.used = True
        return inst

    def close(self) -> None:
        """Terminate and free every instance, except those of an FMU that returned fmiFatal (no call allowed)."""
        dead = {p for (p, *_), i in self._instances.items() if i.fatal}
        for (path, *_), inst in self._instances.items():
            if path in dead:
                continue
            try:
                inst.fmu.terminate()
            except Exception:
                pass
            inst.free()
        for u in self._unpacked.values():
            u.cleanup()
        self._instances.clear()
        self._unpacked.clear()
