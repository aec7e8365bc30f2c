"""The score of a candidate: worst case over the box of the objective, plus constraint penalties."""
from __future__ import annotations

import math
from typing import Any

FAILED = 1e6            # a candidate with a failed or diverged run
UNSETTLED = 1e3         # objective never reached (e.g. not settled within the run)
PENALTY = 20.0          # score per 100 % violation of a worst-case limit


def worst(rows: list[dict], metric: str) -> tuple[float, int]:
    """(worst value, row index) of a metric over the runs; nan counts as infinitely bad."""
    best_i, best_v = 0, -math.inf
    for i, r in enumerate(rows):
        v = r["metrics"].get(metric)
        v = math.inf if v is None or not math.isfinite(v) else float(v)
        if v > best_v:
            best_i, best_v = i, v
    return best_v, best_i


def nominal(rows: list[dict]) -> list[dict]:
    """The runs at the nominal point of the box (every factor 1)."""
    return [r for r in rows if all(abs(f - 1.0) < 1e-12 for f in r["point"].values())]


def score(rows: list[dict], objective: str, limits: dict[str, float], case: str = "worst",
          nominal_limits: dict[str, float] | None = None) -> dict[str, Any]:
    """{'cost', 'worst': {metric: value}, 'feasible'} of a candidate's runs: the objective over all runs
    (case 'worst') or over the nominal point's runs (case 'nominal', worst over the noise seeds); `limits`
    hold for the worst case over the box, `nominal_limits` for the nominal point (worst over the seeds)."""
    bad = [r for r in rows if r["status"] != "ok"]
    out: dict[str, Any] = {"worst": {}, "feasible": not bad}
    if bad:
        out["cost"] = FAILED
        r = bad[0]
        out["reason"] = f"box point {r.get('point', {})}, seed {r.get('seed')}: {r['status']}: {r['reason']}"
        return out
    obj, _ = worst(rows if case == "worst" else nominal(rows), objective)
    out["objective"] = obj
    cost = obj if math.isfinite(obj) else UNSETTLED
    checks = [(m, lim, rows, "worst") for m, lim in limits.items()]
    checks += [(m, lim, nominal(rows), "nominal") for m, lim in (nominal_limits or {}).items()]
    for metric, limit, subset, where in checks:
        v, _ = worst(subset, metric)
        out.setdefault(where, {})[metric] = v
        excess = max(0.0, v / limit - 1.0) if math.isfinite(v) else 100.0
        if excess > 0:
            out["feasible"] = False
        cost += PENALTY * excess
    out["cost"] = cost
    return out
