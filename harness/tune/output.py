"""What a tuning writes: the best gains as a scenario variant (best_variant.toml), a report of the worst
case over the box (report.md) and the same as JSON (result.json)."""
from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path
from typing import Any

from ..files import write_atomic
from .cost import nominal, worst
from .spec import TuneSpec


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    return json.dumps(str(v))                 # a TOML basic string is a JSON string


def variant_toml(name: str, command: str, table: dict, gains: dict[str, float]) -> str:
    """A [[variants]] block: for every tuned instance its FMU path and all its parameters of the base
    variant with the tuned values in place."""
    lines = [f"# tuned: {command}", "[[variants]]", f"name = {_toml_value(name)}"]
    for inst in sorted({g.split(".", 1)[0] for g in gains}):
        spec = table["fmus"][inst]
        params = dict(spec.get("parameters", {}))
        params.update({g.split(".", 1)[1]: v for g, v in gains.items() if g.startswith(inst + ".")})
        lines += [f"[variants.fmus.{inst}]", f"path = {_toml_value(spec['path'])}",
                  f"[variants.fmus.{inst}.parameters]"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in params.items()]
    text = "\n".join(lines) + "\n"
    tomllib.loads(text)                       # what we write must read back
    return text


def _fmt(x: Any) -> str:
    if isinstance(x, float):
        return "nan" if math.isnan(x) else f"{x:.4g}"
    return str(x)


def _factors(point: dict[str, float], axes: list[str]) -> str:
    return ", ".join(f"{point[a]:.3g}" for a in axes)


def report(spec: TuneSpec, best: dict, n_evals: int, command: str) -> tuple[str, dict]:
    """(report.md text, result.json content) for the best candidate."""
    rows = best["rows"]
    metrics = [spec.objective, *[m for m in spec.limits if m != spec.objective]]
    for m in ("settling_time", "overshoot", "sse", "offset", "peak_u"):
        if m not in metrics:
            metrics.append(m)
    worst_case = {}
    for m in metrics:
        v, i = worst(rows, m)
        worst_case[m] = {"value": v, "point": rows[i]["point"], "seed": rows[i]["seed"]}
    nominal_rows = nominal(rows)
    axes = sorted(spec.box)
    md = [f"# Tuning result\n\ncommand: `{command}`\n",
          f"objective: {spec.objective} ({spec.case} case); candidates scored: {n_evals}; "
          f"best cost {best['cost']:.4g} "
          f"({'meets' if best['feasible'] else 'violates'} the worst-case limits "
          f"{', '.join(f'{k} <= {v:g}' for k, v in spec.limits.items()) or '(none)'}"
          f"{''.join(f', nominal {k} <= {v:g}' for k, v in spec.nominal_limits.items())})\n",
          "## Best gains\n", "| parameter | value |", "|---|---|"]
    md += [f"| {k} | {v:.4g} |" for k, v in best["gains"].items()]
    md += ["\n## Worst case over the box\n", f"| metric | worst | at ({', '.join(axes)}) factors | noise seed |",
           "|---|---|---|---|"]
    for m, w in worst_case.items():
        md.append(f"| {m} | {_fmt(w['value'])} | {_factors(w['point'], axes)} | {w['seed']} |")
    md += ["\n## Every run of the best candidate\n",
           f"| {' | '.join(axes)} | seed | status | {' | '.join(metrics)} |",
           "|" + "---|" * (len(axes) + 2 + len(metrics))]
    for r in rows:
        cells = [_factors(r["point"], [a]) for a in axes] + [str(r["seed"]), r["status"]]
        cells += [_fmt(r["metrics"].get(m, float("nan"))) for m in metrics]
        md.append(f"| {' | '.join(cells)} |")
    result = {"command": command, "gains": best["gains"], "cost": best["cost"], "feasible": best["feasible"],
              "worst_case": worst_case, "nominal": nominal_rows, "n_evaluations": n_evals}
    return "\n".join(md) + "\n", result


def write(out: Path, name: str, spec: TuneSpec, table: dict, best: dict, n_evals: int, command: str) -> None:
    """best_variant.toml, report.md and result.json in the tuning folder."""
    md, result = report(spec, best, n_evals, command)
    toml_text = variant_toml(name, command, table, best["gains"])
    write_atomic(out / "best_variant.toml", lambda p: p.write_text(toml_text))
    write_atomic(out / "report.md", lambda p: p.write_text(md))
    write_atomic(out / "result.json", lambda p: p.write_text(json.dumps(result, indent=2, default=str) + "\n"))
