"""Loading FMI 2.0 Co-Simulation FMUs with fmpy: check the archive, extract once (harness.archives), capture
the FMU's log, set/get by name."""
from __future__ import annotations

import shutil
from ctypes import c_void_p
from pathlib import Path
from typing import Any

from fmpy import calloc, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

from . import archives
from .errors import FmuError, ScenarioError
from .suggest import hint, path_hint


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
        if self.md.fmiVersion != "2.0" or self.md.coSimulation is None:
            raise ScenarioError(f"{path}: not an FMI 2.0 Co-Simulation FMU")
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
    """One instance of an FMU (Co-Simulation, or Model Exchange for tests), with its log in `log`."""

    def __init__(self, unpacked: Unpacked, name: str, kind: str = "CS", logging_on: bool = False):
        self.unpacked, self.name, self.md = unpacked, name, unpacked.md
        identifier = (self.md.coSimulation if kind == "CS" else self.md.modelExchange).modelIdentifier
        cls = FMU2Slave if kind == "CS" else FMU2Model
        self.fmu = cls(guid=self.md.guid, unzipDirectory=unpacked.dir, modelIdentifier=identifier,
                       instanceName=name)
        self.log: list[tuple[int, str]] = []
        self.categories: list[str] = []                    # log category of each entry of self.log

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
        self.fmu.instantiate(callbacks=self._cb, loggingOn=logging_on)
        self.used = False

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
        try:
            return fn(*args)
        except FMICallException as e:
            raise FmuError(f"{self.name}: {what} failed ({e.function} returned status {e.status}): "
                           f"{self.last_error()}", e.status) from None

    def set(self, **values: Any) -> None:
        """Set variables by name with the fmi2Set* function of their type."""
        for name, value in values.items():
            var = self.vars[name]
            setter = {"Real": (self.fmu.setReal, float), "Integer": (self.fmu.setInteger, int),
                      "Boolean": (self.fmu.setBoolean, bool)}[var.type]
            self.call(f"setting {name} = {value!r}", setter[0], [var.valueReference], [setter[1](value)])

    def get(self, name: str) -> Any:
        var = self.vars[name]
        getter = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger, "Boolean": self.fmu.getBoolean}
        return self.call(f"reading {name}", getter[var.type], [var.valueReference])[0]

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


class Pool:
    """FMUs extracted once and instances reused across runs (reset between them)."""

    def __init__(self) -> None:
        self._unpacked: dict[Path, Unpacked] = {}
        self._instances: dict[tuple[Path, str], Instance] = {}

    def unpacked(self, path: Path) -> Unpacked:
        if path not in self._unpacked:
            self._unpacked[path] = Unpacked(path)
        return self._unpacked[path]

    def instance(self, path: Path, name: str) -> Instance:
        """A fresh-state instance: new, or an earlier one after fmi2Reset."""
        key = (path, name)
        inst = self._instances.get(key)
        if inst is None:
            inst = self._instances[key] = Instance(self.unpacked(path), name)
        elif inst.used:
            inst.log.clear()
            inst.categories.clear()
            inst.call("fmi2Reset", inst.fmu.reset)
        inst.used = True
        return inst

    def close(self) -> None:
        for inst in self._instances.values():
            try:
                inst.fmu.terminate()
            except Exception:
                pass
            inst.free()
        for u in self._unpacked.values():
            u.cleanup()
        self._instances.clear()
        self._unpacked.clear()
