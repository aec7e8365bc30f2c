"""One variant of a scenario file as a plain scenario table (what sweeps and tunings run)."""
from __future__ import annotations

from ..errors import ScenarioError
from ..scenario import variants


def select_variant(raw: dict, name: str | None, where: str) -> dict:
    """The merged table of variant `name` of a raw scenario table ([sweep] kept, [[variants]] dropped).
    A scenario without variants needs no name; one with variants needs one of them."""
    if "variants" not in raw:
        if name is not None:
            raise ScenarioError(f"{where}: has no [[variants]]; drop --variant {name}")
        return raw
    found = dict(variants(raw, where))
    if name is None:
        raise ScenarioError(f"{where}: has variants {', '.join(found)}; choose one with --variant")
    if name not in found:
        raise ScenarioError(f"{where}: no variant named '{name}' (variants: {', '.join(found)})")
    table = dict(found[name])
    table["name"] = name
    return table
