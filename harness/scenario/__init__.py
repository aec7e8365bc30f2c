"""Scenario files: the format (format.py), its JSON Schema (schema.py, scenario.schema.json), command-line
overrides (overrides.py) and the loader (loader.py)."""
from __future__ import annotations

from .format import (COUPLINGS, MAX_RECORD_BYTES, Connection, FmuSpec, Scenario, build, deep_merge, load_raw,
                     split_name, variants)
from .loader import load
from .overrides import apply_overrides, parse_value
from .schema import check_name, schema, validate

__all__ = ["COUPLINGS", "MAX_RECORD_BYTES", "Connection", "FmuSpec", "Scenario", "apply_overrides", "build",
           "check_name", "deep_merge", "load", "load_raw", "parse_value", "schema", "split_name", "validate",
           "variants"]
