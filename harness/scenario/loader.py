"""Loading a scenario file: schema check of the raw file, variants, command-line overrides, values."""
from __future__ import annotations

from pathlib import Path

from . import ssp_in
from .format import Scenario, build, load_raw, variants
from .overrides import apply_overrides


def load(path: str | Path, overrides: list[str] | None = None) -> list[Scenario]:
    """Load a scenario file (and its variants), or an SSP system (.ssp, .ssd: harness.scenario.ssp_in), with
    optional --set overrides."""
    path = Path(path)
    raw = load_raw(path)
    base = ssp_in.read(path)[1] if ssp_in.is_ssp(path) else path.parent     # an SSP system: its FMUs' folder
    out = []
    for name, table in variants(raw, str(path)):
        table = apply_overrides(table, overrides or [])          # the command line wins over variants
        sc = build(table, name, base, f"{path}" + (f" (variant {name})" if "variants" in raw else ""))
        sc.source_file = path
        out.append(sc)
    return out
