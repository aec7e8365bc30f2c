"""Helpers for harness tests: write scenario files into a temporary folder, run the CLI."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from fmuutil import FMU_DIR, ROOT


def require_ecos() -> None:
    """Skip the calling test when ECOS's Python binding cannot load: ecospy is an optional extra, and its shared
    library needs the Debian package libtbb12 (.ci/run installs it; a fresh machine may not have it)."""
    try:
        import ecospy  # noqa: F401
    except (ImportError, OSError) as e:
        pytest.skip(f"ECOS cannot load ({e}): Debian package libtbb12 missing")

# the closed loop plant <-> controller with yd = 10 L/min and the metric roles (after the [fmus] tables)
WIRING = """
[[connections]]
from = "plant.y_meas"
to = "controller.y"
[[connections]]
from = "controller.u"
to = "plant.u"
[sources]
"controller.yd" = { type = "constant", value = 10.0 }
[record]
variables = ["plant.y", "controller.u", "controller.yd"]
[metrics]
output = "plant.y"
reference = "controller.yd"
control = "controller.u"
"""

PLANT_PID = f"""
name = "plant_pid"
[experiment]
stop_time = 40.0
step = 1e-3
coupling = "jacobi"
[fmus.plant]
path = "{FMU_DIR / 'GlueDosingPlant.fmu'}"
[fmus.controller]
path = "{FMU_DIR / 'Pid.fmu'}"
""" + WIRING


def write(tmp: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp / name
    path.write_text(text)
    return path


def cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """Run `python -m harness ...` as a user would."""
    return subprocess.run([sys.executable, "-m", "harness", *args], cwd=cwd, capture_output=True, text=True)


def cli_module(module: str, *args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """Run `python -m MODULE ...` (a module's own command line, e.g. harness.tune.merge) as a user would."""
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, capture_output=True, text=True)
