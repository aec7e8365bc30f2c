"""Sweep results: DIR/sweep.csv (one row per run), DIR/summary.md and .json (with metric units), plots and
DIR/report.html."""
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


def sweep_units(table: dict, base_dir: Path) -> tuple[dict[str, Path], dict[str, str], dict[str, Any]]:
    """(FMU paths by instance, {metric: unit}, variables) of a sweep's scenario table, from its FMUs' model
    descriptions."""
    from ..results.metrics import metric_units
    from ..results.variables import variables
    fmus = {inst: (base_dir / spec["path"]).resolve() for inst, spec in table.get("fmus", {}).items()
            if isinstance(spec, dict) and isinstance(spec.get("path"), str)}
    info, roles = variables(fmus), table.get("metrics", {})

    def unit(name: Any) -> str:
        return info[name].unit if isinstance(name, str) and name in info else ""
    units = metric_units(dict.fromkeys(METRIC_KEYS), unit(roles.get("output")), unit(roles.get("control")),
                         {k: unit(v) for k, v in roles.get("estimates", {}).items()})
    return fmus, units, info


def write_report(out: Path, sweep: SweepDef, rows: dict[int, dict], name: str, table: dict | None = None,
                 base_dir: Path | None = None) -> dict[str, Any]:
    """Write sweep.csv, summary.md/.json, the plots and report.html for the runs finished so far (`table`:
    the scenario without its [sweep], for units and the report)."""
    fmus, units, info = sweep_units(table, base_dir or Path.cwd()) if table is not None else ({}, {}, {})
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
        "timeout": sum(r["status"] == "timeout" for r in ordered),
        "share_settled_2pct": len(settled) / n if n else float("nan"),
        "claims": sweep.claims,
        "share_meeting_claims": sum(meets(r, sweep.claims) for r in ordered) / n if n else float("nan"),
        "percentiles": {},
        "units": units,
    }
    for k in METRIC_KEYS:
        v = _finite([r["metrics"].get(k) for r in ok])
        if v.size:
            summary["percentiles"][k] = {p: float(np.percentile(v, q)) for p, q in
                                         (("min", 0), ("p5", 5), ("p50", 50), ("p95", 95), ("max", 100))}
    write_json(out / "summary.json", summary)
    lines = [f"# Sweep {name}", "",
             f"{n} of {sweep.n_runs} runs done: {len(ok)} ok, {summary['failed']} failed, "
             f"{summary['diverged']} diverged, {summary['timeout']} timed out.", "",
             f"- settled within 2 %: {100 * summary['share_settled_2pct']:.1f} % of the runs",
             f"- meeting the claims ({', '.join(f'{k} <= {v:g}' for k, v in sweep.claims.items())}): "
             f"{100 * summary['share_meeting_claims']:.1f} %", "",
             "| metric | unit | min | p5 | p50 | p95 | max |", "|---|---|---|---|---|---|---|"]
    for k, p in summary["percentiles"].items():
        lines.append(f"| {k} | {units.get(k, '')} | "
                     + " | ".join(f"{p[q]:.4g}" for q in ("min", "p5", "p50", "p95", "max")) + " |")
    bad = [r for r in ordered if r["status"] != "ok"]
    if bad:
        lines += ["", "Failed or diverged runs:", ""] + [f"- run {r['index']}: {r['reason']}" for r in bad[:50]]
    write_text(out / "summary.md", "\n".join(lines) + "\n")
    plots = _plots(out, sweep, ok, units, info) if ok else []
    from ..results.report import sweep_report
    sweep_report(out, name, summary, table or {}, sweep.as_table(), fmus, units, plots)
    return summary


def _plots(out: Path, sweep: SweepDef, ok: list[dict], units: dict[str, str], info: dict[str, Any]) -> list[str]:
    """histograms.png and sweep_<axis>.png; returns their file names."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from ..results.plots import save_figure
    from ..results.variables import label
    fig, axes = plt.subplots(1, len(PLOTTED), figsize=(4 * len(PLOTTED), 3.2))
    for a, k in zip(axes, PLOTTED):
        v = _finite([r["metrics"].get(k) for r in ok])
        if v.size:
            a.hist(v, bins=min(30, max(5, v.size // 4)))
        a.set_xlabel(f"{k} [{units[k]}]" if units.get(k) else k)
    axes[0].set_ylabel("runs")
    save_figure(fig, out / "histograms.png")
    names = ["histograms.png"]
    for axis in sweep.axes:
        x = [r["params"].get(axis) for r in ok]
        fig, axes = plt.subplots(1, len(PLOTTED), figsize=(4 * len(PLOTTED), 3.2))
        for a, k in zip(axes, PLOTTED):
            y = [r["metrics"].get(k) for r in ok]
            pts = [(xi, yi) for xi, yi in zip(x, y) if isinstance(yi, (int, float)) and yi is not None
                   and math.isfinite(yi)]
            if pts:
                a.plot(*zip(*pts), ".", alpha=0.6)
            a.set_xlabel(label(axis, info, width=24))
            a.set_ylabel(f"{k} [{units[k]}]" if units.get(k) else k)
        names.append(f"sweep_{axis.replace('.', '_')}.png")
        save_figure(fig, out / names[-1])
    return names
