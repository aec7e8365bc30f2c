"""Signal sources for unconnected inputs, evaluated on arrays of communication times."""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .errors import ScenarioError

Signal = Callable[[np.ndarray], np.ndarray]


def _num(spec: dict, key: str, where: str, default: float | None = None) -> float:
    value = spec.get(key, default)
    if value is None:
        raise ScenarioError(f"{where}: '{key}' is missing")
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"{where}: '{key}' must be a finite number, not {value!r}")
    return float(value)


def _table(spec: dict, base_dir: Path, where: str) -> Signal:
    path = base_dir / str(spec.get("file", ""))
    try:
        with open(path, newline="") as f:
            rows = [r for r in csv.reader(f) if r and not r[0].lstrip().startswith("#")]
    except OSError:
        raise ScenarioError(f"{where}: cannot read table file {path}") from None
    try:
        data = np.array([[float(x) for x in r[:2]] for r in rows[1:]])       # header row first
    except (ValueError, IndexError):
        raise ScenarioError(f"{where}: {path} must have a header and two numeric columns (time, value)") from None
    if data.ndim != 2 or len(data) < 1 or np.any(np.diff(data[:, 0]) < 0) or not np.all(np.isfinite(data)):
        raise ScenarioError(f"{where}: {path} needs finite rows with non-decreasing time")
    interp = spec.get("interpolation", "linear")
    if interp not in ("linear", "previous"):
        raise ScenarioError(f"{where}: interpolation must be 'linear' or 'previous'")
    tt, vv = data[:, 0], data[:, 1]
    if interp == "linear":
        return lambda t: np.interp(t, tt, vv)
    return lambda t: vv[np.clip(np.searchsorted(tt, t, side="right") - 1, 0, len(vv) - 1)]


def make_source(spec: dict[str, Any], base_dir: Path, where: str) -> Signal:
    """A vectorised signal t -> value from a [sources] entry.

    constant: value | step: before, after, time | square: low, high, period, duty (0.5), delay (0)
    ramp: initial, slope, time (0), final (optional cap) | sine: amplitude, frequency [Hz], offset, phase [rad]
    table: file (CSV: header, time, value), interpolation linear | previous
    """
    kind = spec["type"]
    known = {"constant": {"value"}, "step": {"before", "after", "time"},
             "square": {"low", "high", "period", "duty", "delay"}, "ramp": {"initial", "slope", "time", "final"},
             "sine": {"amplitude", "frequency", "offset", "phase"}, "table": {"file", "interpolation"}}
    if kind not in known:
        raise ScenarioError(f"{where}: unknown source type {kind!r} (one of {', '.join(known)})")
    extra = set(spec) - known[kind] - {"type"}
    if extra:
        raise ScenarioError(f"{where}: unknown key(s) {', '.join(sorted(extra))} for a {kind} source")
    if kind == "constant":
        v = _num(spec, "value", where)
        return lambda t: np.full(np.shape(t), v)
    if kind == "step":
        a, b, t0 = _num(spec, "before", where, 0.0), _num(spec, "after", where), _num(spec, "time", where, 0.0)
        return lambda t: np.where(t >= t0 - 1e-12, b, a)
    if kind == "square":
        lo, hi = _num(spec, "low", where, 0.0), _num(spec, "high", where)
        period, duty, delay = _num(spec, "period", where), _num(spec, "duty", where, 0.5), _num(spec, "delay", where, 0.0)
        if period <= 0 or not 0 < duty < 1:
            raise ScenarioError(f"{where}: square needs period > 0 and 0 < duty < 1")
        def square(t: np.ndarray) -> np.ndarray:
            phase = np.mod((t - delay) / period + 1e-12, 1.0)
            return np.where((t >= delay - 1e-12) & (phase < duty), hi, lo)
        return square
    if kind == "ramp":
        y0, k, t0 = _num(spec, "initial", where, 0.0), _num(spec, "slope", where), _num(spec, "time", where, 0.0)
        cap = spec.get("final")
        cap = None if cap is None else _num(spec, "final", where)
        def ramp(t: np.ndarray) -> np.ndarray:
            v = y0 + k * np.maximum(t - t0, 0.0)
            return v if cap is None else (np.minimum(v, cap) if k >= 0 else np.maximum(v, cap))
        return ramp
    if kind == "sine":
        a, f = _num(spec, "amplitude", where), _num(spec, "frequency", where)
        off, ph = _num(spec, "offset", where, 0.0), _num(spec, "phase", where, 0.0)
        return lambda t: off + a * np.sin(2 * np.pi * f * t + ph)
    return _table(spec, base_dir, where)
