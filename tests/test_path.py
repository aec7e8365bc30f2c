"""Time-optimal path of the trajectory option (traj_shape = 1, controller/common/path.c), checked against
independent computations: scipy's response of the nominal model (eq. 15) to the path's input, and the
minimum arrival time of a linear programme over sampled inputs (a different method: no switching structure
assumed, only |u| <= bound and the state at rest at yd at the end)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import signal
from scipy.optimize import linprog

from fmuutil import Fmu, initialized_controller, run_cs
from test_fmi_layer import expect_error

A0, A1, A2, G = 0.284, 1.587, 2.358, 0.02899          # the controllers' nominal model (eq. 16 defaults)
BOUND = 195.0
H = 1e-3
PATH = {"trajectory": True, "traj_shape": 1, "traj_u_max": BOUND, "solver_step": H}
OUTPUTS = ["yd_f", "u_ref", "traj_arrival"]


def _nominal() -> signal.StateSpace:
    """r''' = -a0 r - a1 r' - a2 r'' + g u, state (r, r', r'')"""
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-A0, -A1, -A2]])
    return signal.StateSpace(a, np.array([[0.0], [0.0], [G]]), np.eye(3), np.zeros((3, 1)))


def lp_arrival(x0: list[float], y1: float, bound: float, h: float = 0.005, horizon: float = 12.0) -> float:
    """The earliest N h at which some input held over steps of h, |u| <= bound, brings the nominal model from
    the state x0 = (r, r', r'') to rest at y1 (all three states), by bisection over N of linear-programme
    feasibility."""
    d = _nominal().to_discrete(h)
    ad, bd = d.A, d.B[:, 0]
    x0, x1 = np.asarray(x0, dtype=float), np.array([y1, 0.0, 0.0])

    def feasible(n: int) -> bool:
        cols, p = [], bd.copy()
        for _ in range(n):                    # x(n) = ad^n x0 + sum_k ad^(n-1-k) bd u_k
            cols.append(p)
            p = ad @ p
        gamma = np.array(cols[::-1]).T
        rhs = x1 - np.linalg.matrix_power(ad, n) @ x0
        res = linprog(np.zeros(n), A_eq=gamma, b_eq=rhs, bounds=[(-bound, bound)] * n, method="highs")
        return res.status == 0

    lo, hi = 1, int(horizon / h)
    assert feasible(hi)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return hi * h


def _path(y0: float, yd, stop: float, **params) -> dict[str, np.ndarray]:
    return run_cs("HgoSmcDsc", stop, H, [*OUTPUTS, "ref1", "ref2", "ref3"], inputs={"y": lambda t: y0, "yd": yd},
                  params={**PATH, "y": y0, "yd": yd(0.0), **params})


@pytest.mark.parametrize("y0, y1", [(0.0, 10.0), (5.0, 15.0), (15.0, 8.0)])
def test_the_path_is_bang_bang_with_two_switches_and_arrives_at_rest_at_the_minimum_time(y0, y1):
    r = _path(y0, lambda t: y1, 9.0)
    arrival = r["traj_arrival"][0]
    moving = r["time"] < arrival - H
    u = r["u_ref"]
    assert np.all(np.abs(np.abs(u[moving]) - BOUND) < 1e-9)            # bang-bang at the bound
    assert np.count_nonzero(np.diff(np.sign(u[moving]))) == 2          # three arcs
    assert np.allclose(u[r["time"] > arrival + H], A0 * y1 / G, rtol=1e-12)
    # the path is the nominal model's response to that input (scipy, the input held over each step)
    _, x, _ = signal.lsim(_nominal(), u, r["time"], X0=[y0, 0.0, 0.0], interp=False)
    assert np.max(np.abs(x[:, 0] - r["yd_f"])) < 2e-3 * abs(y1 - y0)
    rest = r["time"] > arrival + H
    assert np.max(np.abs(x[rest, 0] - y1)) < 2e-3 * abs(y1 - y0) and np.max(np.abs(x[rest, 1])) < 0.02
    # minimum time: sampled inputs (h = 5 ms) cannot arrive earlier than the continuous optimum, and
    # come within about two of their steps of it
    t_lp = lp_arrival([y0, 0.0, 0.0], y1, BOUND)
    assert t_lp - 0.012 <= arrival <= t_lp + 1e-3, (arrival, t_lp)


def test_a_setpoint_change_mid_path_plans_again_from_where_the_path_is():
    """yd 10 -> 4 at t = 2 s, when the path is at 2.55 L/min and rising fast: planned again from that state,
    braking at once, and at rest at 4 at the minimum time from there (which overshoots 4: the path cannot
    stop sooner)"""
    r = _path(0.0, lambda t: 10.0 if t < 2.0 else 4.0, 10.0)
    t = r["time"]
    before, after = r["traj_arrival"][t < 2.0 + H / 2], r["traj_arrival"][t > 2.0 + H / 2]   # planned in the step from 2 s
    assert np.all(before == before[0]) and np.all(after == after[0]) and after[0] != before[0]
    k = int(round(2.0 / H))
    assert r["u_ref"][k + 1] == -BOUND
    late = t > after[0] + H
    assert np.max(np.abs(r["yd_f"][late] - 4.0)) < 2e-3
    t_lp = lp_arrival([r["ref1"][k], r["ref2"][k], r["ref3"][k]], 4.0, BOUND)
    assert t_lp - 0.012 <= after[0] - 2.0 <= t_lp + 1e-3, (after[0] - 2.0, t_lp)


def test_a_setpoint_the_bound_cannot_hold_falls_back_to_the_saturated_feedback():
    """a0 yd / g = 245 > 195 at yd = 25: no rest input, no plan; the path is that of traj_shape 0"""
    shaped = _path(0.0, lambda t: 25.0, 3.0)
    feedback = _path(0.0, lambda t: 25.0, 3.0, traj_shape=0)
    assert np.all(shaped["traj_arrival"] == 0.0)
    assert np.array_equal(shaped["yd_f"], feedback["yd_f"]) and np.array_equal(shaped["u_ref"], feedback["u_ref"])


def test_fmu_state_mid_path_continues_bit_identically():
    ctrl = initialized_controller("HgoSmcDsc", PATH, 0.0, 10.0)
    vrs = [ctrl.vr(k) for k in OUTPUTS]

    def steps(inst: Fmu, t0: float, n: int) -> list[list[float]]:
        out = []
        for k in range(n):
            inst.fmu.doStep(t0 + k * 0.01, 0.01)
            out.append(inst.fmu.getReal(vrs))
        return out

    steps(ctrl, 0.0, 250)
    blob = ctrl.fmu.serializeFMUstate(ctrl.fmu.getFMUstate())
    first = steps(ctrl, 2.5, 400)
    other = Fmu("HgoSmcDsc", name="other")
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(blob))
    assert steps(other, 2.5, 400) == first
    assert first[0][2] > 2.5                                           # restored in the middle of the plan
    for inst in (other, ctrl):
        inst.free()


@pytest.mark.parametrize("kind, params, words", [
    ("ME", {}, ["traj_shape", "Co-Simulation"]),
    ("CS", {"a0": 1.0, "a1": 0.5, "a2": 0.5}, ["traj_shape", "real, distinct and stable"]),   # complex poles
])
def test_time_optimal_path_refuses_what_it_cannot_plan(kind, params, words):
    ctrl = Fmu("HgoSmcDsc", kind=kind)
    ctrl.fmu.setupExperiment(startTime=0.0)
    ctrl.set(**{**PATH, **params})
    ctrl.fmu.enterInitializationMode()
    expect_error(ctrl, ctrl.fmu.exitInitializationMode, *words)
    ctrl.free()


@pytest.mark.parametrize("y0, y1", [(0.0, 10.0), (5.0, 15.0)])
def test_the_path_enters_the_band_near_the_settling_floor(y0, y1):
    """Arriving at rest is not the same as entering the 2 % band for good: the linear programme of
    harness/tune/floor.py (inputs held for 10 ms, the plant's own lags) bounds the band entry from below, and the
    planned path comes within 0.15 s of it (the feedback path at traj_bw = 2 does not: 5.75 / 6.91 s)."""
    from harness.tune.floor import Move, plant_lags, settling_floor
    from fmuutil import fmu_path
    floor = settling_floor(plant_lags(fmu_path("GlueDosingPlant")), Move(y0, y1, -BOUND, BOUND), h=0.01,
                           horizon=10.0)
    entries = []
    for shape in (1, 0):
        r = _path(y0, lambda t: y1, 10.0, traj_shape=shape, traj_bw=2.0)
        outside = np.nonzero(np.abs(r["yd_f"] - y1) > 0.02 * abs(y1 - y0))[0]
        entries.append(r["time"][outside[-1] + 1])
    print(f"{y0:g} -> {y1:g}: band entered at {entries[0]:.3f} s (feedback path {entries[1]:.3f} s), floor "
          f"{floor:.2f} s")
    assert floor - 0.01 <= entries[0] <= floor + 0.15
    assert entries[1] > floor + 0.5
