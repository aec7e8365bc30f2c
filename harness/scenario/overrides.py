"""Command-line overrides of a scenario: `--set instance.param=value` and `--set experiment.key=value`."""
from __future__ import annotations

import copy
import tomllib
from typing import Any

from ..errors import ScenarioError
from .format import split_name
from .schema import experiment_keys, unknown_message


def parse_value(text: str) -> Any:
    """Value of a --set override: TOML syntax (1e-3, true, "x"), else the plain string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(raw: dict, overrides: list[str]) -> dict:
    """Apply 'instance.param=value' and 'experiment.key=value' overrides to a raw scenario table."""
    out = copy.deepcopy(raw)
    for item in overrides:
        if "=" not in item:
            raise ScenarioError(f"--set {item}: expected instance.param=value or experiment.key=value")
        key, text = item.split("=", 1)
        inst, param = split_name(key.strip(), f"--set {item}")
        value = parse_value(text.strip())
        if inst == "experiment":                  # an instance cannot be named so (the schema refuses it)
            keys = experiment_keys()
            if param not in keys:
                raise ScenarioError(unknown_message(f"--set {item}", "experiment key", param, keys))
            out.setdefault("experiment", {})[param] = value
            continue
        fmus = out.get("fmus", {})
        if inst not in fmus:
            raise ScenarioError(f"--set {item}: no FMU instance named '{inst}' (instances: "
                                f"{', '.join(fmus) or 'none'}; or experiment.KEY)")
        fmus[inst].setdefault("parameters", {})[param] = value
    return out


def isolate_all(raw: dict) -> dict:
    """Copy of a raw scenario table with every FMU instance in a process of its own (`--isolate`)."""
    out = copy.deepcopy(raw)
    for spec in out.get("fmus", {}).values():
        if isinstance(spec, dict):
            spec["isolation"] = "process"
    return out
