"""Export a scenario as an SSP 1.0 package (SystemStructure.ssd + FMUs + a parameter set .ssv).

The FMUs go to resources/, the connections become SSD connections, parameters and constant sources become
the parameter set resources/<name>.ssv (bound to the system, names 'instance.variable'). Non-constant
sources cannot be expressed in SSP 1.0 and are refused.
"""
from __future__ import annotations

import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

from ..files import write_atomic
from ..fmu import Unpacked
from ..errors import ScenarioError
from ..scenario import Scenario, split_name

NS = ('xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
      'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
      'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"')
TYPES = {"Real": "ssc:Real", "Integer": "ssc:Integer", "Boolean": "ssc:Boolean"}


def _value(vtype: str, value) -> str:
    if vtype == "Boolean":
        return f'<ssv:Boolean value="{"true" if value else "false"}"/>'
    if vtype == "Integer":
        return f'<ssv:Integer value="{int(value)}"/>'
    return f'<ssv:Real value="{float(value)!r}"/>'


def parameter_set(sc: Scenario, models: dict[str, Unpacked], name: str) -> str:
    """The .ssv text: the scenario's parameters and constant sources as start values."""
    rows = []
    for inst, spec in sc.fmus.items():
        for p, value in spec.parameters.items():
            rows.append((f"{inst}.{p}", models[inst].variable(p, f"{sc.name} [fmus.{inst}]").type, value))
    for dst, src in sc.sources.items():
        if src["type"] != "constant":
            raise ScenarioError(f"{sc.name}: source for '{dst}' is {src['type']}; SSP 1.0 can only carry constants")
        inst, var = split_name(dst, f"{sc.name} [sources]")
        rows.append((dst, models[inst].variable(var, f"{sc.name} [sources]").type, src["value"]))
    params = "\n".join(f'    <ssv:Parameter name={quoteattr(n)}>{_value(t, v)}</ssv:Parameter>' for n, t, v in rows)
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<ssv:ParameterSet {NS} version="1.0" name={quoteattr(name)}>\n'
            f'  <ssv:Parameters>\n{params}\n  </ssv:Parameters>\n</ssv:ParameterSet>\n')


def system_structure(sc: Scenario, models: dict[str, Unpacked], system: str, ssv: str, extra: list[str]) -> str:
    """The SystemStructure.ssd text; `extra` lists further 'instance.output' connectors to expose."""
    used: dict[str, dict[str, str]] = {inst: {} for inst in sc.fmus}
    for c in sc.connections:
        for q in (c.src, c.dst):
            inst, var = split_name(q, sc.name)
            used[inst][var] = models[inst].variable(var, sc.name).causality
    for q in extra:
        inst, var = split_name(q, sc.name)
        used[inst][var] = models[inst].variable(var, sc.name).causality
    comps = []
    for inst, spec in sc.fmus.items():
        conns = "\n".join(
            f'          <ssd:Connector name={quoteattr(v)} kind="{kind}">'
            f'<{TYPES[models[inst].variables[v].type]}/></ssd:Connector>'
            for v, kind in used[inst].items())
        comps.append(f'      <ssd:Component name={quoteattr(inst)} type="application/x-fmu-sharedlibrary" '
                     f'source="resources/{spec.path.name}">\n        <ssd:Connectors>\n{conns}\n'
                     f'        </ssd:Connectors>\n      </ssd:Component>')
    links = "\n".join(
        '      <ssd:Connection startElement={} startConnector={} endElement={} endConnector={}/>'.format(
            *map(quoteattr, (*split_name(c.src, sc.name), *split_name(c.dst, sc.name)))) for c in sc.connections)
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription {NS} version="1.0" '
            f'name={quoteattr(system)}>\n  <ssd:System name={quoteattr(system)}>\n'
            f'    <ssd:ParameterBindings>\n      <ssd:ParameterBinding source="resources/{ssv}"/>\n'
            f'    </ssd:ParameterBindings>\n    <ssd:Elements>\n' + "\n".join(comps) +
            '\n    </ssd:Elements>\n' +
            (f'    <ssd:Connections>\n{links}\n    </ssd:Connections>\n' if links else '') + '  </ssd:System>\n' +
            f'  <ssd:DefaultExperiment startTime="{sc.start_time!r}" stopTime="{sc.stop_time!r}"/>\n'
            '</ssd:SystemStructureDescription>\n')


def export(sc: Scenario, out: Path, system: str, extra: list[str] | None = None) -> Path:
    """Write the .ssp archive `out` (temporary name, then rename)."""
    models = {inst: Unpacked(spec.path) for inst, spec in sc.fmus.items()}
    try:
        names = [spec.path.name for spec in sc.fmus.values()]
        ssv = f"{sc.name}.ssv"
        ssd = system_structure(sc, models, system, ssv, extra or [])
        values = parameter_set(sc, models, sc.name)
    finally:
        for m in models.values():
            m.cleanup()
    def write(tmp: Path) -> None:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("SystemStructure.ssd", ssd)
            z.writestr(f"resources/{ssv}", values)
            for spec, name in zip(sc.fmus.values(), names):
                if f"resources/{name}" not in z.namelist():      # two instances may share one FMU
                    z.write(spec.path, f"resources/{name}")
    out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(out, write)
    return out
