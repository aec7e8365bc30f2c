"""One variant of a scenario file as a plain scenario table (what sweeps and tunings run)."""
from __future__ import annotations

from ..errors import ScenarioError
from ..scenario import variants
from ..suggest import hint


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
        raise ScenarioError(f"--variant {name}: {where} has no variant '{name}'{hint(name, found)} "
                            f"(variants: {', '.join(found)})")
    table = dict(found[name])
    table["name"] = name
    return table


def select_variant_item(raw: dict, name: str | None) -> dict:
    """The [[variants]] entry named `name` as written in the file (without its name; {} for none)."""
    for item in raw.get("variants", []) if name is not None else []:
        if item.get("name") == name:
            return {k: v for k, v in item.items() if k != "name"}
    return {}
