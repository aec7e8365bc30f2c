"""Loading a scenario file: schema check of the raw file, variants, command-line overrides, values."""
from __future__ import annotations

from pathlib import Path

from ..errors import ScenarioError
from ..suggest import hint
from . import ssp_in
from .format import Scenario, build, load_raw, variants
from .overrides import apply_overrides


def choose(found: list[str], chosen: list[str] | None, where: str) -> list[str]:
    """The variants named in `chosen` (all if None), in file order; an unknown name is refused naming the
    file's variants."""
    if not chosen:
        return found
    for name in chosen:
        if name not in found:
            raise ScenarioError(f"--variant {name}: {where} has no variant '{name}'{hint(name, found)} "
                                f"(variants: {', '.join(found)})")
    return [n for n in found if n in chosen]


def load(path: str | Path, overrides: list[str] | None = None, variant: list[str] | None = None
         ) -> list[Scenario]:
    """Load a scenario file (its variants, or those named in `variant`), or an SSP system (.ssp, .ssd:
    harness.scenario.ssp_in), with optional --set overrides, which apply to the loaded variants only."""
    path = Path(path)
    raw = load_raw(path)
    base = ssp_in.read(path)[1] if ssp_in.is_ssp(path) else path.parent     # an SSP system: its FMUs' folder
    has_variants = "variants" in raw
    if variant and not has_variants:
        raise ScenarioError(f"--variant {variant[0]}: {path} has no [[variants]]; drop --variant")
    tables = dict(variants(raw, str(path)))
    out = []
    for name in choose(list(tables), variant, str(path)):
        label = f" (variant {name})" if has_variants else ""
        table = apply_overrides(tables[name], overrides or [], label)     # the command line wins over variants
        sc = build(table, name, base, f"{path}{label}")
        sc.source_file = path
        sc.variant = name if has_variants else None
        out.append(sc)
    return out
