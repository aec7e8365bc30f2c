"""Model Exchange FMUs (FMI 2.0 and 3.0) in the co-simulation master: the master integrates them between
communication points itself (slave.py), with CVode or fixed-step RK4 (solvers.py), and steps them like a
Co-Simulation instance (instance.py). ME instances run in the Python loop."""
from __future__ import annotations

from typing import Any

from ..errors import ScenarioError
from .slave import MeSlave
from .solvers import METHODS

INTERFACES = ("cs", "me")
__all__ = ["INTERFACES", "METHODS", "MeSlave", "check_integrator", "has_cs", "has_me", "interface"]


def has_cs(md: Any) -> bool:
    """Can the master step this FMU as Co-Simulation (FMI 2.0 CS)?"""
    return md.fmiVersion == "2.0" and md.coSimulation is not None


def has_me(md: Any) -> bool:
    """Does the FMU have a Model Exchange interface the master can integrate (FMI 2.0 or 3.0)?"""
    return md.modelExchange is not None and (md.fmiVersion == "2.0" or md.fmiVersion.startswith("3"))


def interface(md: Any, requested: str | None, where: str) -> str:
    """'cs' or 'me' for an FMU: the requested one (`interface` in its [fmus.x] table), else CS when it has
    it, else ME; a ScenarioError naming the FMU if that interface is missing."""
    if requested is None:
        requested = "cs" if has_cs(md) else "me"
    if requested not in INTERFACES:
        raise ScenarioError(f"{where}: interface must be one of {', '.join(INTERFACES)}, not {requested!r}")
    if requested == "cs" and not has_cs(md):
        raise ScenarioError(f"{where}: {md.modelName} has no FMI 2.0 Co-Simulation interface"
                            + (" (use interface = \"me\")" if has_me(md) else ""))
    if requested == "me" and not has_me(md):
        raise ScenarioError(f"{where}: {md.modelName} has no FMI 2.0/3.0 Model Exchange interface")
    return requested


def check_integrator(spec: dict, chosen: str, where: str) -> None:
    """An [fmus.x.integrator] table: only for ME, a known method, a step for rk4 (ScenarioError otherwise)."""
    if not spec:
        return
    if chosen != "me":
        raise ScenarioError(f"{where}: an integrator is only used with interface = \"me\"")
    method = spec.get("method", "cvode")
    if method not in METHODS:
        raise ScenarioError(f"{where}: method must be one of {', '.join(METHODS)}, not {method!r}")
    if method == "rk4" and "step" not in spec:
        raise ScenarioError(f"{where}: method \"rk4\" needs a step (s)")
