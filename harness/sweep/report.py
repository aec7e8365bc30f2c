"""Sweep results: DIR/sweep.csv (one row per run), DIR/summary.md and .json, plots."""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..results.outputs import METRIC_KEYS, write_json, write_text
from .definition import SweepDef

PLOTTED = ("settling_time", "overshoot", "sse", "iae")


def _cell(x: Any) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    return repr(x) if isinstance(x, float) else str(x)


def _finite(values: list[Any]) -> np.ndarray:
    return np.array([v for v in values if isinstance(v, (int, float)) and v is not None and math.isfinite(v)])


def meets(row: dict, claims: dict[str, float]) -> bool:
    """An ok run whose metrics all exist and are within the claims' upper bounds."""
    m = row["metrics"]
    return row["status"] == "ok" and all(isinstance(m.get(k), (int, float)) and m[k] is not None
                                         and math.isfinite(m[k]) and m[k] <= bound for k, bound in claims.items())


def write_report(out: Path, sweep: SweepDef, rows: dict[int, dict], name: str) -> dict[str, Any]:
    """Write sweep.csv, summary.md/.json and the plots for the runs finished so far."""
    ordered = [rows[i] for i in sorted(rows)]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["index", *sweep.axes, "status", "reason", *METRIC_KEYS])
    for r in ordered:
        w.writerow([r["index"], *(_cell(r["params"].get(a)) for a in sweep.axes), r["status"], r["reason"],
                    *(_cell(r["metrics"].get(k)) for k in METRIC_KEYS)])
    write_text(out / "sweep.csv", buf.getvalue())

    ok = [r for r in ordered if r["status"] == "ok"]
    settled = [r for r in ok if isinstance(r["metrics"].get("settling_time"), float)
               and math.isfinite(r["metrics"]["settling_time"])]
    n = len(ordered)
    summary: dict[str, Any] = {
        "sweep": name, "runs_total": sweep.n_runs, "runs_done": n, "ok": len(ok),
        "failed": sum(r["status"] == "failed" for r in ordered),
        "diverged": sum(r["status"] == "diverged" for r in ordered),
        "share_settled_2pct": len(settled) / n if n else float("nan"),
        "claims": sweep.claims,
        "share_meeting_claims": sum(meets(r, sweep.claims) for r in ordered) / n if n else float("nan"),
        "percentiles": {},
    }
    for k in METRIC_KEYS:
        v = _finite([r["metrics"].get(k) for r in ok])
        if v.size:
            summary["percentiles"][k] = {p: float(np.percentile(v, q)) for p, q in
                                         (("min", 0), ("p5", 5), ("p50", 50), ("p95", 95), ("max", 100))}
    write_json(out / "summary.json", summary)
    lines = [f"# Sweep {name}", "",
             f"{n} of {sweep.n_runs} runs done: {len(ok)} ok, {summary['failed']} failed, "
             f"{summary['diverged']} diverged.", "",
             f"- settled within 2 %: {100 * summary['share_settled_2pct']:.1f} % of the runs",
             f"- meeting the claims ({', '.join(f'{k} <= {v:g}' for k, v in sweep.claims.items())}): "
             f"{100 * summary['share_meeting_claims']:.1f} %", "",
             "| metric | min | p5 | p50 | p95 | max |", "|---|---|---|---|---|---|"]
    for k, p in summary["percentiles"].items():
        lines.append(f"| {k} | " + " | ".join(f"{p[q]:.4g}" for q in ("min", "p5", "p50", "p95", "max")) + " |")
    bad = [r for r in ordered if r["status"] != "ok"]
    if bad:
        lines += ["", "Failed or diverged runs:", ""] + [f"- run {r['index']}: {r['reason']}" for r in bad[:50]]
    write_text(out / "summary.md", "\n".join(lines) + "\n")
    if ok:
        _plots(out, sweep, ok)
    return summary


def _plots(out: Path, sweep: SweepDef, ok: list[dict]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from ..results.plots import save_figure
    fig, axes = plt.subplots(1, len(PLOTTED), figsize=(4 * len(PLOTTED), 3.2))
    for a, k in zip(axes, PLOTTED):
        v = _finite([r["metrics"].get(k) for r in ok])
        if v.size:
            a.hist(v, bins=min(30, max(5, v.size // 4)))
        a.set_xlabel(k)
    axes[0].set_ylabel("runs")
    save_figure(fig, out / "histograms.png")
    for axis in sweep.axes:
        x = [r["params"].get(axis) for r in ok]
        fig, axes = plt.subplots(1, len(PLOTTED), figsize=(4 * len(PLOTTED), 3.2))
        for a, k in zip(axes, PLOTTED):
            y = [r["metrics"].get(k) for r in ok]
            pts = [(xi, yi) for xi, yi in zip(x, y) if isinstance(yi, (int, float)) and yi is not None
                   and math.isfinite(yi)]
            if pts:
                a.plot(*zip(*pts), ".", alpha=0.6)
            a.set_xlabel(axis)
            a.set_ylabel(k)
        save_figure(fig, out / f"sweep_{axis.replace('.', '_')}.png")
