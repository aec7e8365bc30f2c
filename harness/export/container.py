"""The closed loop of a scenario as one FMU, with fmpy's container FMU (fmpy.container_fmu).

The container steps its components one after the other with the scenario's step and copies every
connection after the step, like the harness's Jacobi order (tested: identical trajectories). Constant
sources become container inputs (start = the constant), Real parameters container parameters, recorded
variables container outputs. Three workarounds for fmpy 0.3.32, documented in README.md:
- its FMI 2 writer gives connections the type 'Real', which its binary rejects: connectors typed Float64;
- its binary numbers FMI 2 variables from 1 (FMI 3 reserves 0 for time): an independent 'time' first;
- it reads Integer and Boolean variables of FMI 2 components with fmi2GetReal: such parameters are refused.
fmpy ships its container binary for linux64, win64 and darwin64; the archive keeps only those platforms that
every component carries too (ours carry all three), so it never declares a platform it cannot run on.
"""
from __future__ import annotations

import copy
import io
import shutil
import tempfile
import uuid
import zipfile
from pathlib import Path

from fmpy import read_model_description
from fmpy.container_fmu.cli import create_container_fmu
from fmpy.container_fmu.config import Component, Configuration, Connection
from fmpy.model_description import CoSimulation, DefaultExperiment, ModelDescription, ModelVariable, Unknown

from ..files import write_atomic
from ..errors import ScenarioError
from ..scenario import Scenario, split_name
from . import require_fmi2


def _variable(name: str, causality: str, start: str | None = None, variability: str = "continuous"
              ) -> ModelVariable:
    v = ModelVariable(name=name, causality=causality, type="Real", variability=variability, valueReference=0)
    v.start = start
    return v


def _float64(v: ModelVariable) -> ModelVariable:
    w = copy.copy(v)
    w.type = "Float64"
    return w


def platforms(fmu: Path) -> set[str]:
    """The platform folders binaries/<platform>/ that hold a file in the FMU archive."""
    with zipfile.ZipFile(fmu) as z:
        return {n.split("/")[1] for n in z.namelist() if n.startswith("binaries/") and n.count("/") >= 2
                and not n.endswith("/")}


def keep_platforms(container: Path, carried: set[str]) -> None:
    """Rewrite the container archive without the binaries/<platform>/ folders of fmpy's container binary
    for which some component has no binary: the container declares only platforms it can run on."""
    drop = platforms(container) - carried
    if not drop:
        return
    data = container.read_bytes()
    with zipfile.ZipFile(io.BytesIO(data)) as zin, zipfile.ZipFile(container, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            parts = item.filename.split("/")
            if not (parts[0] == "binaries" and len(parts) > 1 and parts[1] in drop):
                zout.writestr(item, zin.read(item))


def build(sc: Scenario, out: Path, name: str) -> Path:
    """Write the container FMU `out` for the scenario (temporary name, then rename)."""
    require_fmi2(sc, "container export")
    comps, mvars = {}, {}
    for inst, spec in sc.fmus.items():
        md = read_model_description(str(spec.path))
        comps[inst] = Component(inst, spec.path, md)
        mvars[inst] = {v.name: v for v in md.modelVariables}
    md = ModelDescription(fmiVersion="2.0", modelName=name, description=sc.description or sc.name,
                          instantiationToken="{%s}" % uuid.uuid5(uuid.NAMESPACE_URL, f"glue-dosing/{name}/{sc.name}"),
                          coSimulation=CoSimulation(modelIdentifier="container_fmu"))
    md.coSimulation.fixedInternalStepSize = sc.step
    md.defaultExperiment = DefaultExperiment()
    md.defaultExperiment.startTime, md.defaultExperiment.stopTime = repr(sc.start_time), repr(sc.stop_time)
    md.defaultExperiment.stepSize = repr(sc.step)
    variables, mappings, outputs = [_variable("time", "independent")], {}, []
    for inst, spec in sc.fmus.items():
        for p, value in spec.parameters.items():
            if mvars[inst][p].type != "Real":
                raise ScenarioError(f"{sc.name}: {inst}.{p} is {mvars[inst][p].type}; fmpy's container reads FMI 2 "
                                    "Integer/Boolean variables as Real, so only Real parameters can be set")
            v = _variable(f"{inst}.{p}", "parameter", repr(float(value)), "fixed")
            variables.append(v)
            mappings[v] = [(comps[inst], mvars[inst][p])]
    for dst, src in sc.sources.items():
        if src["type"] != "constant":
            raise ScenarioError(f"{sc.name}: source for '{dst}' is {src['type']}; the container takes constants")
        inst, var = split_name(dst, sc.name)
        v = _variable(dst, "input", repr(float(src["value"])))
        variables.append(v)
        mappings[v] = [(comps[inst], mvars[inst][var])]
    for q in sc.record or []:
        inst, var = split_name(q, sc.name)
        v = _variable(q, "output")
        variables.append(v)
        mappings[v] = [(comps[inst], mvars[inst][var])]
        outputs.append(Unknown(index=len(variables), variable=v))
    md.modelVariables, md.outputs, md.initialUnknowns = variables, outputs, list(outputs)
    conns = []
    for c in sc.connections:
        (si, sv), (di, dv) = split_name(c.src, sc.name), split_name(c.dst, sc.name)
        conns.append(Connection(comps[si], [_float64(mvars[si][sv])], comps[di], [_float64(mvars[di][dv])]))
    cfg = Configuration(parallelDoStep=False, modelDescription=md, components=list(comps.values()),
                        connections=conns, variableMappings=mappings)
    work = Path(tempfile.mkdtemp(prefix="container-"))
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        carried = set.intersection(*(platforms(spec.path) for spec in sc.fmus.values()))

        def write(tmp: Path) -> None:
            create_container_fmu(cfg, work, tmp)                # fmpy empties `work`, builds there
            keep_platforms(tmp, carried)
        write_atomic(out, write)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return out
