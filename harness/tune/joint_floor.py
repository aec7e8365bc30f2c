"""The nominal plant's settling floor while the whole combined box must hold its own targets (issue 31).

    python -m harness.tune.joint_floor --first 1.0 --exact 1.4
    python -m harness.tune.joint_floor --first 1.0 --first-sd 2 --exact 2.0 --seen 0.3

`harness.tune.floor` bounds the worst plant of the box. This bounds the nominal one (gain factor 1 at the
nominal delay) when every other plant of the box must still settle by L + `--box-settle` within `--box-overshoot`:
the smallest T such that inputs exist that settle the nominal plant by L + T with overshoot <= `--overshoot` and
every other plant by its L + box-settle. What the controller knows decides which plants share an input:
- the delay: until the nominal plant's response is `--seen` s old, the input is the same as for the longest delay
  (`--long-delay`), whose plants learn their gain `--first` s after their own response (exactly: optimistic);
- the gain at the nominal delay, in two stages: `--first` s after the response it is known only to within
  `--first-sd` Cramer-Rao standard deviations (the bound of `floor --gain-information` for that window), so the
  nominal plant shares its input with the gain that far above it (or below: both cases are branches), and
  `--exact` s after the response it is known exactly. The other gains of the box are told exactly at `--first`.
Every plant is the linear cascade of GlueDosingPlant's three lags (as in harness.tune.floor), so a band that
holds for two gains sharing an input holds for every gain between them. Sharing fewer inputs than a real
controller must only lowers the floor: the result is a lower bound for any controller whose gain estimate is
no better than that at `--first` and not exact before `--exact`.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.optimize

from ..core.errors import HarnessError
from .floor import DEFAULT_FMU, Lags, Move, gain_information, plant_lags


@dataclass(frozen=True)
class Knowledge:
    """When the controller can tell plants apart (seconds after the nominal plant's first response)."""

    first: float          # the gain known to within +-first_error (relative) ...
    first_error: float
    exact: float          # ... and exactly from here
    seen: float = 0.3     # the nominal delay told from the long one


@dataclass(frozen=True)
class Box:
    """The combined box's plants other than the nominal one and their targets."""

    delay: float = 2.65
    long_delay: float = 3.445
    gains: tuple[float, ...] = (0.85, 1.15)
    settle: float = 6.8          # s after each plant's delay
    overshoot: float = 0.02
    nominal_overshoot: float = 0.005


class _Programme:
    """Band constraints of plants that share input segments, on one absolute time grid (h, horizon)."""

    def __init__(self, lags: Lags, move: Move, h: float, horizon: float, check: int):
        self.h, self.n, self.check, self.move = h, int(round(horizon / h)), check, move
        self.p = lags.pulse_response(h, self.n)
        self.segments: list[tuple[int, int]] = []
        self.plants: list[tuple[float, float, list[int], float, float]] = []
        if move.y0 != 0.0:
            raise HarnessError("the joint floor starts from rest at 0 L/min (--from 0)")

    def segment(self, start: float, stop: float | None = None) -> int:
        """A new input segment over [start, stop) s (to the horizon without stop)."""
        a = min(int(round(start / self.h)), self.n)
        b = self.n if stop is None else min(max(int(round(stop / self.h)), a), self.n)
        self.segments.append((a, b))
        return len(self.segments) - 1

    def plant(self, gain: float, delay: float, segments: list[int], settle: float, overshoot: float) -> None:
        """A plant driven by the inputs of `segments` (covering the grid), settled by `settle` s from the move."""
        self.plants.append((gain, delay, segments, settle, overshoot))

    def feasible(self) -> bool:
        offsets = np.cumsum([0] + [b - a for a, b in self.segments])
        step, a_rows, b_rows = self.move.y1 - self.move.y0, [], []
        for gain, delay, segs, settle, overshoot in self.plants:
            d = int(round(delay / self.h))
            rows = np.arange(d + self.check, self.n + 1, self.check)
            block = np.zeros((len(rows), offsets[-1]))
            for s in segs:
                a, b = self.segments[s]
                for r, i in enumerate(rows):                       # output at i from inputs j < i - d
                    j = np.arange(a, min(b, i - d))
                    block[r, offsets[s] + j - a] = gain * self.p[i - d - j]
            late = rows * self.h >= settle - 1e-9
            a_rows += [block, -block[late]]
            b_rows += [np.full(len(rows), step * (1 + overshoot)), np.full(int(late.sum()), -step * (1 - self.move.band))]
        res = scipy.optimize.linprog(np.zeros(offsets[-1]), A_ub=np.vstack(a_rows), b_ub=np.concatenate(b_rows),
                                     bounds=[(self.move.u_min, self.move.u_max)] * int(offsets[-1]), method="highs")
        return res.status == 0


def nominal_feasible(lags: Lags, move: Move, box: Box, know: Knowledge, settle: float, h: float = 0.01,
                     tail: float = 10.0, check: int = 2) -> bool:
    """Whether inputs settle the nominal plant by box.delay + settle while the box holds its targets."""
    L0, L1 = box.delay, box.long_delay
    lp = _Programme(lags, move, h, max(L0, L1) + tail, check)
    seen = L0 + know.seen                       # nothing is told apart before the nominal delay is
    first, exact = max(L0 + know.first, seen), max(L0 + know.exact, seen)
    shared = lp.segment(0.0, seen)
    # the nominal delay: every gain until the first estimate, then the two edges of its interval until exact
    near = lp.segment(seen, first)
    if know.first_error > 0:      # the estimate at an edge: the nominal gain and the one 2 errors beyond it
        for edge in (1.0 + 2.0 * know.first_error, 1.0 - 2.0 * know.first_error):
            branch = lp.segment(first, exact)
            lp.plant(1.0, L0, [shared, near, branch, lp.segment(exact)], L0 + settle, box.nominal_overshoot)
            lp.plant(edge, L0, [shared, near, branch, lp.segment(exact)], L0 + box.settle, box.overshoot)
    else:
        lp.plant(1.0, L0, [shared, near, lp.segment(first)], L0 + settle, box.nominal_overshoot)
    for k in box.gains:
        lp.plant(k, L0, [shared, near, lp.segment(first)], L0 + box.settle, box.overshoot)
    if L1 > L0:       # the long delay: its gains share the input until their own first estimate (exact)
        told = max(L1 + know.first, seen)
        far = lp.segment(seen, told)
        for k in (1.0,) + box.gains:
            lp.plant(k, L1, [shared, far, lp.segment(told)], L1 + box.settle, box.overshoot)
    return lp.feasible()


def nominal_floor(lags: Lags, move: Move, box: Box, know: Knowledge, h: float = 0.01, tail: float = 10.0,
                  check: int = 2, resolution: float = 0.02) -> float:
    """The smallest settling (s after the nominal delay, to `resolution`) the nominal plant can reach; inf if
    the box's targets cannot all be held. With check C > 1 the band is checked every C samples (a lower bound)."""
    lo, hi = 0.0, box.settle
    if not nominal_feasible(lags, move, box, know, hi, h, tail, check):
        return float("inf")
    while hi - lo > resolution + 1e-9:
        mid = round((lo + hi) / 2 / resolution) * resolution
        if mid <= lo or mid >= hi:
            break
        if nominal_feasible(lags, move, box, know, mid, h, tail, check):
            hi = mid
        else:
            lo = mid
    return hi


def main(argv: list[str] | None = None) -> int:
    """Command line: print the nominal plant's floor under the box's targets."""
    ap = argparse.ArgumentParser(prog="python -m harness.tune.joint_floor", description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu", type=Path, default=DEFAULT_FMU, help="the plant FMU whose lags are used")
    ap.add_argument("--to", dest="y1", type=float, default=10.0, help="setpoint (L/min) from rest")
    ap.add_argument("--delay", type=float, default=2.65, help="the nominal dead time (s)")
    ap.add_argument("--long-delay", type=float, default=3.445, help="the longest dead time of the box (s)")
    ap.add_argument("--gain", type=float, action="append", help="the box's other K_b factors (default 0.85, 1.15)")
    ap.add_argument("--box-settle", type=float, default=6.8, help="every other plant settles by its L + this (s)")
    ap.add_argument("--box-overshoot", type=float, default=2.0, help="their overshoot bound (%%)")
    ap.add_argument("--overshoot", type=float, default=0.5, help="the nominal plant's overshoot bound (%%)")
    ap.add_argument("--first", type=float, required=True, help="the first gain estimate, s after the response")
    ap.add_argument("--first-sd", type=float, default=0.0, help="its error in Cramer-Rao sd of that window (0: exact)")
    ap.add_argument("--exact", type=float, help="the gain known exactly, s after the response (default --first)")
    ap.add_argument("--seen", type=float, default=0.3, help="the nominal delay told from the long one, s after "
                    "the response")
    ap.add_argument("--noise-sd", type=float, default=0.01, help="measurement noise sd per sample (L/min)")
    ap.add_argument("--step", type=float, default=0.01, help="communication step h (s)")
    ap.add_argument("--check", type=int, default=2, help="check the band every CHECK samples (lower bound)")
    a = ap.parse_args(argv)
    try:
        exact = a.first if a.exact is None else a.exact
        if not (a.seen >= 0.0 and 0.0 <= a.first <= exact):
            raise HarnessError(f"need 0 <= --seen, 0 <= --first <= --exact (got {a.seen}, {a.first}, {exact})")
        lags = plant_lags(a.fmu)
        move = Move(0.0, a.y1)
        sd = gain_information(lags, move.u_max, a.first, a.noise_sd, a.step)[0] if a.first_sd > 0 else 0.0
        error = a.first_sd * sd
        box = Box(a.delay, a.long_delay, tuple(a.gain or (0.85, 1.15)), a.box_settle, a.box_overshoot / 100,
                  a.overshoot / 100)
        t = nominal_floor(lags, move, box, Knowledge(a.first, error, exact, a.seen), a.step, check=a.check)
    except HarnessError as e:
        print(f"harness: error: {e}", file=sys.stderr)
        return 2
    print(f"nominal plant (K_b x 1, L = {a.delay:g} s), the box held to L + {a.box_settle:g} s and {a.box_overshoot:g} %, "
          f"gain +-{100 * error:.2f} % at L + {a.first:g} s, exact at L + {exact:g} s, delay told at L + {a.seen:g} s: "
          f"floor L + {t:.2f} s = {a.delay + t:.2f} s at <= {a.overshoot:g} % (band checked every {a.check} samples)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
