"""The checks of a run in its folder: report.html's "Checks" section and one tube plot per reference check
(the reference, its tolerance tube, the result and the points outside the tube, marked)."""
from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from .expect import Outcome


def tube_plot(path: Path, o: Outcome) -> None:
    """tube_<variable>.png: top, the reference, the tube (shaded) and the result; bottom, the same relative to
    the reference (result - reference inside the tube's edges - reference), every point outside in red."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from ..results.plots import save_figure
    tube, (t_ref, y_ref) = o.tube, o.reference
    at = np.interp(tube.time, t_ref, y_ref)
    bad = tube.outside
    fig, (ax, dx) = plt.subplots(2, 1, figsize=(9, 6), sharex=True, height_ratios=(3, 2))
    ax.fill_between(tube.time, tube.lower, tube.upper, color="tab:green", alpha=0.3, label="tube")
    ax.plot(t_ref, y_ref, color="tab:green", lw=1, label="reference")
    ax.plot(tube.time, tube.value, color="tab:blue", lw=1, label="result")
    dx.fill_between(tube.time, tube.lower - at, tube.upper - at, color="tab:green", alpha=0.3, label="tube")
    dx.plot(tube.time, tube.value - at, color="tab:blue", lw=1, label="result - reference")
    if bad.any():
        label = f"outside the tube ({int(bad.sum())} of {len(bad)} points)"
        ax.plot(tube.time[bad], tube.value[bad], "o", color="tab:red", ms=3, label=label)
        dx.plot(tube.time[bad], (tube.value - at)[bad], "o", color="tab:red", ms=3)
        t0, t1 = float(tube.time[bad][0]), float(tube.time[bad][-1])
        pad = max(t1 - t0, 1e-3 * (tube.time[-1] - tube.time[0]))
        if t1 - t0 < 0.3 * (tube.time[-1] - tube.time[0]):      # a short failing stretch: zoom on it
            ax.set_xlim(max(tube.time[0], t0 - pad), min(tube.time[-1], t1 + pad))
    dx.set_xlabel("time [s]")
    ax.set_ylabel(o.check.spec["variable"])
    dx.set_ylabel("minus the reference")
    ax.set_title(f"{o.check.run} {o.check.name}: {'PASS' if o.passed else 'FAIL'}")
    for a in (ax, dx):
        a.legend(loc="best", fontsize=8)
        a.grid(alpha=0.3)
    save_figure(fig, path)


def plot_name(o: Outcome) -> str:
    """File name of a check's tube plot."""
    safe = "".join(c if c.isalnum() or c in "._-" else "_" for c in o.check.spec["variable"])
    return f"tube_{safe}.png"


def sections(out: Path, outcomes: list[Outcome], plots: bool = True) -> list[str]:
    """The "Checks" section of report.html: every check with its line, and the tube plots (failed first)."""
    from ..results.report import image
    failed = sum(not o.passed for o in outcomes)
    fail = '<b style="color:#b00">FAIL</b>'
    left = 'style="text-align:left"'
    rows = "".join(f"<tr><td>{'PASS' if o.passed else fail}</td><td>{html.escape(o.check.name)}</td>"
                   f"<td {left}>{html.escape(o.text)}</td></tr>" for o in outcomes)
    parts = [f"<h2>Checks: {len(outcomes) - failed} passed, {failed} failed</h2>"
             f'<div class="wide"><table><tr><th>result</th><th>check</th><th>numbers</th></tr>{rows}</table></div>']
    tubes = sorted((o for o in outcomes if o.tube is not None and len(o.tube.time)), key=lambda o: o.passed)
    if plots and tubes:
        for o in tubes:
            tube_plot(out / plot_name(o), o)
        parts.append("<h3>Reference tubes</h3>" + "".join(image(out / plot_name(o)) for o in tubes))
    return parts
