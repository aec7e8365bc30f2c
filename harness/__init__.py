"""Co-simulation harness of the glue-dosing FMU toolchain (fmpy based)."""
from __future__ import annotations

__version__ = "0.2.0"
