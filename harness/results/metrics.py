"""Step-response and control-effort metrics of a closed-loop run (keys of metrics.json)."""
from __future__ import annotations

import numpy as np


def _crossing(t: np.ndarray, y: np.ndarray, level: float, rising: bool) -> float:
    """First time y crosses `level` (linear interpolation between samples); nan if never."""
    hit = y >= level if rising else y <= level
    if not hit.any():
        return float("nan")
    k = int(np.argmax(hit))
    if k == 0:
        return float(t[0])
    y0, y1 = y[k - 1], y[k]
    return float(t[k - 1] + (level - y0) / (y1 - y0) * (t[k] - t[k - 1]))


def step_metrics(t: np.ndarray, y: np.ndarray, y0: float, y_final: float, band: float = 0.02) -> dict[str, float]:
    """Rise time (10-90 %), settling time (into +-band of the step and staying), overshoot (%) of one step
    from y0 to y_final, measured from t[0]."""
    step = y_final - y0
    if step == 0:
        return {"rise_time": float("nan"), "settling_time": float("nan"), "overshoot": float("nan")}
    rising = step > 0
    t10 = _crossing(t, y, y0 + 0.1 * step, rising)
    t90 = _crossing(t, y, y0 + 0.9 * step, rising)
    outside = np.abs(y - y_final) > band * abs(step)
    if not outside.any():
        settle = 0.0
    elif outside[-1]:
        settle = float("nan")                    # never settled within the record
    else:
        k = int(np.nonzero(outside)[0][-1])
        settle = float(t[k + 1] - t[0])
    peak = (np.max(y) - y_final) if rising else (y_final - np.min(y))
    return {"rise_time": t90 - t10, "settling_time": settle, "overshoot": max(0.0, float(peak / abs(step) * 100))}


def error_metrics(t: np.ndarray, y: np.ndarray, yd: np.ndarray, tail: float = 2.0) -> dict[str, float]:
    """Integral error criteria and steady-state error (mean |e| over the last `tail` seconds)."""
    e = yd - y
    te = t - t[0]
    last = t >= t[-1] - tail
    return {
        "sse": float(np.mean(np.abs(e[last]))),
        "iae": float(np.trapezoid(np.abs(e), t)),
        "ise": float(np.trapezoid(e * e, t)),
        "itae": float(np.trapezoid(te * np.abs(e), t)),
    }


def effort_metrics(u: np.ndarray) -> dict[str, float]:
    """Peak |u| and total variation of u."""
    return {"peak_u": float(np.max(np.abs(u))), "tv_u": float(np.sum(np.abs(np.diff(u))))}


def observer_metrics(t: np.ndarray, true: dict[str, np.ndarray], est: dict[str, np.ndarray],
                     after: float = 0.5) -> dict[str, float]:
    """RMS of the HGO estimate errors (hgo_rms_x2, hgo_rms_x3) after `after` seconds."""
    m = t >= t[0] + after
    out = {}
    for key in ("x2", "x3"):
        if key in true and key in est:
            out[f"hgo_rms_{key}"] = float(np.sqrt(np.mean((est[key][m] - true[key][m]) ** 2)))
    return out
