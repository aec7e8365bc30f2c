"""Tolerance tube around a reference signal (the csv-compare idea of the Modelica and FMI cross-check tools).

Each reference point (t_i, y_i) gets a value tolerance d_i = abs_tol + rel_tol * |y_i|; the tube's upper
edge U(t) is the largest y_i + d_i (the piecewise-linear curve through those nodes) within [t - time_tol,
t + time_tol], the lower edge L(t) the smallest y_i - d_i. The result, linearly interpolated at each reference
row t, passes there when L(t) <= y(t) <= U(t). Widening in time is what lets a jump (two reference rows at one time, or a steep edge) move by up to time_tol
without failing, while a value error anywhere stays a failure.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class TubeResult:
    """Outcome of one signal against its tube; arrays are at the compared points (the reference's rows)."""
    time: np.ndarray
    value: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    outside: np.ndarray          # bool per point
    max_deviation: float         # max |y - y_ref(t)| over the points (y_ref linearly interpolated)
    max_deviation_time: float
    half_width: float            # d = abs_tol + rel_tol |y_ref| at max_deviation_time
    coverage: str = ""           # non-empty: the result does not cover the reference's time range

    @property
    def passed(self) -> bool:
        return not self.coverage and not bool(self.outside.any())

    @property
    def n_outside(self) -> int:
        return int(self.outside.sum())

    def worst(self) -> tuple[float, float, float, float, float]:
        """(excess beyond the tube, time, value, lower, upper) of the point farthest outside."""
        excess = np.maximum(self.value - self.upper, self.lower - self.value)
        k = int(np.argmax(excess))
        return float(excess[k]), float(self.time[k]), float(self.value[k]), float(self.lower[k]), float(self.upper[k])


def _range_table(values: np.ndarray, op) -> list[np.ndarray]:
    """Sparse table for range queries with `op` (np.maximum or np.minimum): level k holds op over 2^k items."""
    levels = [values]
    while 2 ** len(levels) <= len(values):
        prev, half = levels[-1], 2 ** (len(levels) - 1)
        levels.append(op(prev[:-half], prev[half:]))
    return levels


def _range_query(levels: list[np.ndarray], lo: np.ndarray, hi: np.ndarray, op, empty: float) -> np.ndarray:
    """op over values[lo:hi] for each pair (hi exclusive); `empty` where hi <= lo."""
    out = np.full(lo.shape, empty)
    n = hi - lo
    has = n > 0
    k = np.zeros_like(n)
    k[has] = np.floor(np.log2(n[has])).astype(int)
    for level in np.unique(k[has]):
        sel = has & (k == level)
        tab = levels[level]
        out[sel] = op(tab[lo[sel]], tab[hi[sel] - 2 ** level])
    return out


def envelope(t_ref: np.ndarray, y_ref: np.ndarray, abs_tol: float, rel_tol: float, time_tol: float,
             t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper tube edges at the times `t` (see the module docstring)."""
    t_ref, y_ref, t = (np.asarray(a, dtype=float) for a in (t_ref, y_ref, t))
    d = abs_tol + rel_tol * np.abs(y_ref)
    hi_nodes, lo_nodes = y_ref + d, y_ref - d
    a, b = t - time_tol, t + time_tol
    # nodes inside [a, b], and the edges' piecewise-linear values at a and b themselves
    first = np.searchsorted(t_ref, a, side="left")
    last = np.searchsorted(t_ref, b, side="right")
    up = _range_query(_range_table(hi_nodes, np.maximum), first, last, np.maximum, -np.inf)
    down = _range_query(_range_table(lo_nodes, np.minimum), first, last, np.minimum, np.inf)
    for x in (a, b):
        up = np.maximum(up, np.interp(x, t_ref, hi_nodes))
        down = np.minimum(down, np.interp(x, t_ref, lo_nodes))
    return down, up


def compare(t: np.ndarray, y: np.ndarray, t_ref: np.ndarray, y_ref: np.ndarray, abs_tol: float = 0.0,
            rel_tol: float = 0.0, time_tol: float = 0.0) -> TubeResult:
    """Compare a result signal (t, y) with the tube around (t_ref, y_ref) at the reference's rows (the result
    linearly interpolated there: the reference's resolution is the comparison's); the result must cover the
    reference's time range (to within time_tol and a rounding margin)."""
    t, y, t_ref, y_ref = (np.asarray(a, dtype=float) for a in (t, y, t_ref, y_ref))
    span = max(abs(t_ref[-1]), abs(t_ref[0]), 1.0) * 1e-9 + time_tol
    coverage = ""
    if len(t) == 0 or t[0] > t_ref[0] + span or t[-1] < t_ref[-1] - span:
        got = f"{t[0]:g} .. {t[-1]:g} s" if len(t) else "no points"
        coverage = f"the result covers {got}, the reference {t_ref[0]:g} .. {t_ref[-1]:g} s"
        keep = (t_ref >= t[0]) & (t_ref <= t[-1]) if len(t) else np.zeros(len(t_ref), bool)
    else:
        keep = np.ones(len(t_ref), bool)
    tc, rc = t_ref[keep], y_ref[keep]
    yc = np.interp(tc, t, y) if len(t) else np.array([])
    lower, upper = envelope(t_ref, y_ref, abs_tol, rel_tol, time_tol, tc)
    outside = (yc < lower) | (yc > upper) | ~np.isfinite(yc)
    if len(tc):
        dev = np.abs(yc - rc)
        dev = np.where(np.isfinite(dev), dev, np.inf)
        k = int(np.argmax(dev))
        mdev, mtime, width = float(dev[k]), float(tc[k]), float(abs_tol + rel_tol * abs(rc[k]))
    else:
        mdev, mtime, width = float("nan"), float("nan"), float("nan")
    return TubeResult(tc, yc, lower, upper, outside, mdev, mtime, width, coverage)
