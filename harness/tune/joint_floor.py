"""The nominal plant's settling floor while the other gains of the combined box hold their targets (issue 31).

    python -m harness.tune.joint_floor --exact 1.0
    python -m harness.tune.joint_floor --known 1.0:4.04 --exact 1.5
    python -m harness.tune.joint_floor --cramer-rao 0.6,0.8,1.0,1.2,1.4,1.6,1.8,2.0,2.4,3.0 --sds 2

`harness.tune.floor` bounds the worst plant of the box. This bounds the nominal one (gain factor 1 at the
delay L) when the box's other gains (`--gain`, default 0.85 and 1.15) at that delay must still settle by
L + `--box-settle` within `--box-overshoot`: the nominal plant cannot settle by L + `lo` (no input does it with
overshoot <= `--overshoot` while the others hold theirs) and can by L + `hi`, `hi - lo` = the resolution.
What the controller knows decides which plants share an input (times in s after the first response):
- nothing before `--seen` (the response must be seen first);
- from each stage T:E of `--known` on, the gain to within +-E: the nominal plant shares its input with the gain
  2E away (above, or below: two branches) until a lower error tells them apart (a gain outside the box's range
  on that side needs no target); exactly from `--exact`. The box's other gains are told exactly at the first
  stage. `--cramer-rao T0,..,Tn` grants over [Ti, Ti+1) the error of `--sds` Cramer-Rao standard deviations of
  the window Ti+1 (`floor --gain-information`: the better end, for the full input) and exact from Tn.
Every plant is the linear cascade of GlueDosingPlant's three lags (as in harness.tune.floor), so a band that
holds for two gains sharing an input holds for every gain between them. Sharing fewer inputs than a real
controller must only lowers the floor: `lo` is a lower bound for any controller that knows no more, and with
--cramer-rao for one whose estimate may be that many standard deviations off (at 2 sd, about 1 run in 22). The
delay and the times are taken on the grid of the step h.
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.optimize
import scipy.sparse

from ..core.errors import HarnessError
from .floor import DEFAULT_FMU, Lags, Move, gain_information, plant_lags


@dataclass(frozen=True)
class Knowledge:
    """What the controller knows when (s after the first response): from known[i][0] the gain to within
    +-known[i][1] (relative, errors falling), exactly from `exact`, nothing before `seen`."""

    known: tuple[tuple[float, float], ...]
    exact: float
    seen: float = 0.3


@dataclass(frozen=True)
class Box:
    """The combined box's gains other than the nominal one at the nominal plant's delay, and the targets."""

    delay: float = 2.65
    gains: tuple[float, ...] = (0.85, 1.15)
    settle: float = 6.8          # s after the delay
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
            raise HarnessError("the joint floor starts from rest at 0 L/min")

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
        """Whether the linear programme has a solution (HiGHS, sparse: each plant sees only its segments)."""
        offsets = np.cumsum([0] + [b - a for a, b in self.segments])
        step, blocks, rhs = self.move.y1 - self.move.y0, [], []
        for gain, delay, segs, settle, overshoot in self.plants:
            d = int(round(delay / self.h))
            rows = np.arange(d + self.check, self.n + 1, self.check)
            r_idx, c_idx, vals = [], [], []
            for s in segs:
                a, b = self.segments[s]
                j = np.arange(a, b)
                lag = rows[:, None] - d - j[None, :]              # output at i from inputs j < i - d
                rr, cc = np.nonzero(lag > 0)
                r_idx.append(rr)
                c_idx.append(offsets[s] + cc)
                vals.append(gain * self.p[lag[rr, cc]])
            block = scipy.sparse.csr_matrix((np.concatenate(vals), (np.concatenate(r_idx), np.concatenate(c_idx))),
                                            shape=(len(rows), int(offsets[-1])))
            late = np.nonzero(rows * self.h >= settle - 1e-9)[0]
            blocks += [block, -block[late]]
            rhs += [np.full(len(rows), step * (1 + overshoot)), np.full(len(late), -step * (1 - self.move.band))]
        res = scipy.optimize.linprog(np.zeros(offsets[-1]), A_ub=scipy.sparse.vstack(blocks, format="csr"),
                                     b_ub=np.concatenate(rhs),
                                     bounds=[(self.move.u_min, self.move.u_max)] * int(offsets[-1]), method="highs")
        return res.status == 0


def nominal_feasible(lags: Lags, move: Move, box: Box, know: Knowledge, settle: float, h: float = 0.01,
                     tail: float = 10.0, check: int = 2) -> bool:
    """Whether inputs settle the nominal plant by box.delay + settle while the box holds its targets."""
    L0 = box.delay
    lp = _Programme(lags, move, h, L0 + tail, check)
    seen = L0 + know.seen                       # nothing is told apart before the response is seen
    exact = max(L0 + know.exact, seen)
    times = [min(max(L0 + t, seen), exact) for t, _ in know.known] + [exact]
    shared = lp.segment(0.0, times[0])          # every gain until the first estimate
    if not know.known:
        lp.plant(1.0, L0, [shared, lp.segment(exact)], L0 + settle, box.nominal_overshoot)
    for sign in ((1.0, -1.0) if know.known else ()):
        # the estimate at an edge of its interval: the nominal plant shares its input with the gain two errors
        # away while that error holds (a lower error tells them apart), then the next stage's edge, ...
        reach = max((sign * (k - 1.0) for k in box.gains), default=0.0)   # the box's range on this side
        chain = [lp.segment(times[i], times[i + 1]) for i in range(len(know.known))]
        lp.plant(1.0, L0, [shared, *chain, lp.segment(exact)], L0 + settle, box.nominal_overshoot)
        for i, (_, error) in enumerate(know.known):
            if 2.0 * error <= reach:
                lp.plant(1.0 + sign * 2.0 * error, L0, [shared, *chain[:i + 1], lp.segment(times[i + 1])],
                         L0 + box.settle, box.overshoot)
    for k in box.gains:                         # the box's own gains: told exactly at the first estimate
        lp.plant(k, L0, [shared, lp.segment(times[0])], L0 + box.settle, box.overshoot)
    return lp.feasible()


def nominal_bracket(lags: Lags, move: Move, box: Box, know: Knowledge, h: float = 0.01, tail: float = 10.0,
                    check: int = 2, resolution: float = 0.02) -> tuple[float, float]:
    """(lo, hi), s after the delay: the nominal plant cannot settle by lo and can by hi (hi - lo <= resolution);
    (box.settle, inf) if it cannot even by L + box.settle. With check C > 1 the band is checked every C
    samples (a lower bound still)."""
    lo, hi = 0.0, box.settle
    if not nominal_feasible(lags, move, box, know, hi, h, tail, check):
        return box.settle, float("inf")
    while hi - lo > resolution + 1e-9:
        mid = round((lo + hi) / 2 / resolution) * resolution
        if mid <= lo or mid >= hi:
            break
        if nominal_feasible(lags, move, box, know, mid, h, tail, check):
            hi = mid
        else:
            lo = mid
    return lo, hi


def cramer_rao_knowledge(lags: Lags, move: Move, times: list[float], sds: float, noise_sd: float, h: float,
                         seen: float) -> Knowledge:
    """Knowledge no better than `sds` Cramer-Rao standard deviations: over [t_i, t_i+1) the error of t_i+1 (the
    better end), exactly from the last time, so that the floor stays a lower bound."""
    errors = [sds * gain_information(lags, move.u_max, t, noise_sd, h)[0] for t in times[1:]]
    return Knowledge(tuple(zip(times[:-1], errors)), times[-1], seen)


def _known(text: str) -> tuple[float, float]:
    t, _, e = text.partition(":")
    try:
        return float(t), float(e) / 100.0
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected TIME:ERROR_PERCENT, e.g. 1.0:4.04") from None


def _knowledge(a: argparse.Namespace, lags: Lags, move: Move) -> Knowledge:
    """The --known/--exact or --cramer-rao knowledge, checked: in order, firming up, nothing before --seen."""
    if a.cramer_rao and (a.known or a.exact is not None):
        raise HarnessError("--cramer-rao sets the knowledge itself: give it or --known/--exact, not both")
    if a.cramer_rao:
        try:
            times = [float(t) for t in a.cramer_rao.split(",")]
        except ValueError:
            raise HarnessError(f"--cramer-rao {a.cramer_rao!r}: expected times T0,T1,.. in s") from None
        if len(times) < 2 or times != sorted(set(times)) or times[0] <= 0:
            raise HarnessError(f"--cramer-rao {a.cramer_rao!r}: at least two times, rising, above 0")
        know = cramer_rao_knowledge(lags, move, times, a.sds, a.noise_sd, a.step, a.seen)
    elif a.exact is not None:
        know = Knowledge(tuple(a.known or ()), a.exact, a.seen)
    else:
        raise HarnessError("give --exact (with --known stages before it) or --cramer-rao")
    times = [t for t, _ in know.known] + [know.exact]
    errors = [e for _, e in know.known]
    if know.seen < 0 or times != sorted(times) or times[0] < know.seen or errors != sorted(errors, reverse=True) \
            or any(e <= 0 for e in errors):
        raise HarnessError(f"the knowledge must come in order and firm up: times from --seen {know.seen:g} rising "
                           f"to --exact, errors > 0 falling (got times {times}, errors {errors})")
    return know


def main(argv: list[str] | None = None) -> int:
    """Command line: print the nominal plant's floor under the box's targets (exit 1 if it has none)."""
    ap = argparse.ArgumentParser(prog="python -m harness.tune.joint_floor", description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu", type=Path, default=DEFAULT_FMU, help="the plant FMU whose lags are used")
    ap.add_argument("--to", dest="y1", type=float, default=10.0, help="setpoint (L/min) from rest, > 0")
    ap.add_argument("--delay", type=float, default=2.65, help="the dead time (s)")
    ap.add_argument("--gain", type=float, action="append", help="the box's other K_b factors (default 0.85, 1.15)")
    ap.add_argument("--box-settle", type=float, default=6.8, help="every other gain settles by L + this (s, < 10)")
    ap.add_argument("--box-overshoot", type=float, default=2.0, help="their overshoot bound (%%)")
    ap.add_argument("--overshoot", type=float, default=0.5, help="the nominal plant's overshoot bound (%%)")
    ap.add_argument("--known", type=_known, action="append", metavar="T:E",
                    help="from T s after the response the gain is known to +-E %% (repeat, E falling)")
    ap.add_argument("--exact", type=float, help="the gain known exactly from this many s after the response")
    ap.add_argument("--cramer-rao", metavar="T0,T1,..", help="instead of --known/--exact: over [Ti, Ti+1) the "
                    "gain known to --sds Cramer-Rao sd of Ti+1, exactly from the last time")
    ap.add_argument("--sds", type=float, default=2.0, help="with --cramer-rao: how many sd (default 2)")
    ap.add_argument("--seen", type=float, default=0.3, help="nothing is told before the response is this old (s)")
    ap.add_argument("--noise-sd", type=float, default=0.01, help="measurement noise sd per sample (L/min)")
    ap.add_argument("--step", type=float, default=0.01, help="communication step h (s)")
    ap.add_argument("--check", type=int, default=2, help="check the band every CHECK samples (lower bound)")
    a = ap.parse_args(argv)
    tail = 10.0
    try:
        if not (a.y1 > 0 and a.step > 0 and a.check >= 1 and a.delay >= 0 and 0 < a.box_settle < tail
                and a.sds > 0 and a.noise_sd > 0):
            raise HarnessError(f"need --to > 0, --step > 0, --check >= 1, --delay >= 0, 0 < --box-settle < {tail:g}, "
                               f"--sds > 0, --noise-sd > 0")
        lags = plant_lags(a.fmu)
        move = Move(0.0, a.y1)
        know = _knowledge(a, lags, move)
        box = Box(a.delay, tuple(a.gain or (0.85, 1.15)), a.box_settle, a.box_overshoot / 100, a.overshoot / 100)
        lo, hi = nominal_bracket(lags, move, box, know, a.step, tail, a.check)
    except (HarnessError, ValueError) as e:
        print(f"harness: error: {e}", file=sys.stderr)
        return 2
    stages = ", ".join(f"+-{100 * e:.2f} % from L + {s:g} s" for s, e in know.known)
    told = f"gain {stages + ', ' if stages else ''}exact from L + {know.exact:g} s, nothing before L + {know.seen:g} s"
    head = (f"nominal plant (K_b x 1, L = {a.delay:g} s, <= {a.overshoot:g} %), gains "
            f"{', '.join(f'{k:g}' for k in box.gains)} held to L + {a.box_settle:g} s and {a.box_overshoot:g} %, {told}")
    if hi == float("inf"):
        print(f"{head}: no input settles the nominal plant by L + {a.box_settle:g} s")
        return 1
    print(f"{head}: floor L + {lo:.2f} .. {hi:.2f} s = {a.delay + lo:.2f} .. {a.delay + hi:.2f} s (cannot settle "
          f"sooner than the first; band checked every {a.check} samples)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
