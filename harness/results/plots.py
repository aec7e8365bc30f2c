"""PNG plots of a run, after the paper's figures 5-14, and the comparison overlay."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..files import write_atomic  # noqa: E402
from ..master import RunResult  # noqa: E402


def save_figure(fig, path: Path) -> None:
    """Write a figure as PNG (temporary name, then rename) and close it."""
    fig.tight_layout()
    write_atomic(path, lambda p: fig.savefig(p, dpi=110, format="png"))
    plt.close(fig)


def _pairs(r: RunResult, role: str) -> list[tuple[str, str]]:
    return [(a, b) for a, b in r.scenario.metrics.get(role, []) if a in r.columns and b in r.columns]


def plot_run(out: Path, r: RunResult) -> None:
    """tracking.png (figs. 5/10), control.png, filters.png (6/11), hgo.png (7-8/12-13), surfaces.png (9/14)."""
    m, c, t = r.scenario.metrics, r.columns, r.time
    y, ref, u = c.get(m.get("output", "")), c.get(m.get("reference", "")), c.get(m.get("control", ""))
    if y is not None and ref is not None:
        fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        a.plot(t, ref, "k--", label=m["reference"])
        a.plot(t, y, label=m["output"])
        a.set_ylabel("glue flow [L/min]")
        a.legend()
        b.plot(t, ref - y)
        b.set_ylabel("tracking error [L/min]")
        b.set_xlabel("time [s]")
        a.set_title(f"{r.name}: glue flow tracking")
        save_figure(fig, out / "tracking.png")
    if u is not None:
        fig, a = plt.subplots(figsize=(8, 3.5))
        a.plot(t, u)
        a.set_yscale("symlog", linthresh=100)
        a.set_ylabel("u (symlog)")
        a.set_xlabel("time [s]")
        a.set_title(f"{r.name}: control signal")
        save_figure(fig, out / "control.png")
    true, est = m.get("true_states", {}), m.get("estimates", {})
    hgo = [(true[k], est[k]) for k in true if k in est and true[k] in c and est[k] in c]
    for pairs, fname, title in ((_pairs(r, "filters"), "filters.png", "first-order filters: input vs output"),
                                (hgo, "hgo.png", "HGO estimates vs true states")):
        if pairs:
            fig, axes = plt.subplots(len(pairs), 1, figsize=(8, 3 * len(pairs)), sharex=True, squeeze=False)
            for a, (p, q) in zip(axes[:, 0], pairs):
                a.plot(t, c[p], label=p)
                a.plot(t, c[q], "--", label=q)
                a.legend()
            axes[-1, 0].set_xlabel("time [s]")
            axes[0, 0].set_title(f"{r.name}: {title}")
            save_figure(fig, out / fname)
    surfaces = [s for s in m.get("surfaces", []) if s in c]
    if surfaces:
        fig, axes = plt.subplots(len(surfaces), 1, figsize=(8, 2.5 * len(surfaces)), sharex=True, squeeze=False)
        for a, s in zip(axes[:, 0], surfaces):
            a.plot(t, c[s])
            a.set_ylabel(s)
        axes[-1, 0].set_xlabel("time [s]")
        axes[0, 0].set_title(f"{r.name}: dynamic surfaces")
        save_figure(fig, out / "surfaces.png")


def plot_overlay(path: Path, runs: list[RunResult]) -> None:
    """Flow of every run on one axis (with the first run's reference)."""
    fig, a = plt.subplots(figsize=(8, 4.5))
    for i, r in enumerate(runs):
        m = r.scenario.metrics
        if m.get("output") in r.columns:
            if i == 0 and m.get("reference") in r.columns:
                a.plot(r.time, r.columns[m["reference"]], "k--", lw=1, label="reference")
            a.plot(r.time, r.columns[m["output"]], label=r.name)
    a.set_xlabel("time [s]")
    a.set_ylabel("glue flow [L/min]")
    a.legend()
    a.set_title("comparison")
    save_figure(fig, path)
