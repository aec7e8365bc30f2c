"""Online dead-time estimate of the SMC predictor (issue 21, controller/common/delay_estimator.c): it
converges on a noise-free step, it is held before the response arrives and at rest, the loop with the
estimate is the loop with the exact delay, FMU states carry it, and bad options are refused."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fmuutil import ROOT, Fmu, closed_loop, expect_refused_at_initialization, initialized_controller, scenario_variant
from test_robust_control import PREDICTED, _metrics

NOMINAL_DELAY = 2.65                                  # eq. 14, all the controller is told
ESTIMATING = {**PREDICTED, "predictor": True, "dead_time": NOMINAL_DELAY, "delay_estimation": True,
              "L_min": 1.0, "L_max": 4.0}
H = 1e-2                                              # the communication step of the 10 ms scenarios


def _loop(true_delay: float, ctrl: dict, stop: float = 14.0) -> dict[str, np.ndarray]:
    return closed_loop("HgoSmcDsc", stop, H, plant_params={"dead_time": true_delay}, ctrl_params=ctrl,
                       record=("L_hat",))


@pytest.mark.parametrize("factor", [0.7, 1.0, 1.3])
def test_estimate_converges_on_a_noise_free_step_and_is_held_until_the_response_arrives(factor):
    """Both flows cross the level at sample instants h apart, and the crossings are interpolated
    linearly between samples: the estimate is within one communication step of the plant's delay. Until
    the measured flow moves (t < L) the estimate is still the nominal value."""
    L = factor * NOMINAL_DELAY
    r = _loop(L, ESTIMATING)
    assert abs(r["L_hat"][-1] - L) <= H
    before = r["time"] < L
    assert np.all(r["L_hat"][before] == NOMINAL_DELAY)
    after = r["time"] > L + 2.0                       # the estimate does not move again at rest
    assert np.ptp(r["L_hat"][after]) == 0.0


@pytest.mark.parametrize("factor", [0.7, 1.3])
def test_the_loop_with_the_estimate_is_the_loop_with_the_exact_delay(factor):
    """With the estimate the predictor loop is the one that knows the delay, up to the estimate's error:
    a delay error dL moves y by about dL * max|y'| (y' from the known-delay run)."""
    L = factor * NOMINAL_DELAY
    est = _loop(L, ESTIMATING)
    known = _loop(L, {**PREDICTED, "predictor": True, "dead_time": L})
    dl = abs(est["L_hat"][-1] - L)
    slope = np.max(np.abs(np.gradient(known["y"], known["time"])))
    assert np.max(np.abs(est["y"] - known["y"])) <= 2.0 * (dl + H) * slope
    told = _loop(L, {**PREDICTED, "predictor": True, "dead_time": NOMINAL_DELAY})   # the control: no estimate
    assert np.max(np.abs(told["y"] - known["y"])) > 5.0 * np.max(np.abs(est["y"] - known["y"]))


@pytest.mark.parametrize("factor, kb", [(0.7, 1.15), (1.3, 0.85), (1.0, 1.0)])
def test_gain_estimate_finds_the_pump_gain_and_refines_the_delay(factor, kb):
    """gain_estimation fits the high-passed measured flow to k times the high-passed model flow delayed by
    each candidate L (least squares, noise-free): a K_b error of the plant is a pure gain error of eq. 15
    (g and the static gain scale, the poles stay), so k_hat is the K_b factor and L_hat the plant's delay."""
    L = factor * NOMINAL_DELAY
    r = closed_loop("HgoSmcDsc", 10.0, H, plant_params={"dead_time": L, "K_b": kb * 0.011733041929739355},
                    ctrl_params={**ESTIMATING, "gain_estimation": True}, record=("L_hat", "k_hat"))
    assert abs(r["k_hat"][-1] - kb) <= 0.01 * kb       # measured: 0.2-0.8 % (the model's rounded a_i, g)
    assert abs(r["L_hat"][-1] - L) <= 1e-3
    assert np.all(r["k_hat"][r["time"] < L] == 1.0)


@pytest.mark.parametrize("factor", [0.7, 1.3])
def test_delay_refine_fits_the_delay_alone_and_places_the_loop_on_it(factor):
    """delay_refine: the least-squares fit with the gain kept (rho = 1), noise-free on a minimum-time path,
    moves the timed estimate (within one step, above) to the plant's delay within 2 ms, and the run then is the
    one that was told the delay: after the refit the output differs from it by less than the timed estimate
    alone leaves."""
    L = factor * NOMINAL_DELAY
    shaped = {**ESTIMATING, "traj_shape": 1, "traj_u_max": 199.0, "limit_u": True, "u_min": -200.0, "u_max": 200.0}
    timed = _loop(L, shaped)
    refined = _loop(L, {**shaped, "delay_refine": True, "gain_window": 0.5})
    known = _loop(L, {**shaped, "delay_estimation": False, "dead_time": L})
    assert abs(refined["L_hat"][-1] - L) <= 2e-3
    late = refined["time"] > L + 1.0
    assert (np.max(np.abs(refined["y"][late] - known["y"][late]))
            < np.max(np.abs(timed["y"][late] - known["y"][late])))


def test_path_is_cautious_until_the_gain_is_measured():
    """traj_caution bounds the path's input to traj_caution x traj_u_max while the gain is unknown (before the
    response and during gain_window); the bound is reached, so the caution is what limits the path."""
    L, bound = 2.65, 150.0
    params = {**ESTIMATING, "gain_estimation": True, "traj_caution": 0.5, "traj_u_max": bound}
    r = closed_loop("HgoSmcDsc", 10.0, H, plant_params={"dead_time": L}, ctrl_params=params,
                    record=("u_ref", "k_hat"))
    early = r["time"] < L
    assert np.max(np.abs(r["u_ref"][early])) <= 0.5 * bound + 1e-9
    assert np.max(np.abs(r["u_ref"][early])) >= 0.5 * bound - 1e-6
    free = closed_loop("HgoSmcDsc", 10.0, H, plant_params={"dead_time": L}, ctrl_params={**params, "traj_caution": 1.0},
                       record=("u_ref",))
    assert np.max(np.abs(free["u_ref"][early])) > 0.9 * bound


def test_estimation_off_is_the_predictor_with_the_told_delay():
    """delay_estimation = false (the default) leaves the predictor as it was: L_hat reports dead_time and
    the run is bit-identical to one that does not mention the new parameters."""
    params = {**PREDICTED, "predictor": True, "dead_time": NOMINAL_DELAY}
    a = _loop(2.0, params, stop=6.0)
    b = _loop(2.0, {**params, "delay_estimation": False, "L_min": 0.1, "L_max": 9.0}, stop=6.0)
    assert np.array_equal(a["y"], b["y"]) and np.array_equal(a["u"], b["u"])
    assert np.all(a["L_hat"] == NOMINAL_DELAY)


def _step(ctrl: Fmu, plant: Fmu, t0: float, n: int, yd: float = 10.0) -> list[tuple[float, float, float]]:
    out = []
    for k in range(n):
        t = t0 + k * H
        ctrl.set(y=plant.get("y_meas"), yd=yd)
        plant.set(u=ctrl.get("u"))
        out.append((ctrl.get("u"), ctrl.get("L_hat"), ctrl.get("V_hat")))
        plant.fmu.doStep(t, H)
        ctrl.fmu.doStep(t, H)
    return out


@pytest.mark.parametrize("t_state, extra", [(1.0, {}), (5.0, {}), (4.3, {"delay_refine": True, "gain_window": 0.5})],
                         ids=["response_in_transit", "after_the_estimate", "refining_the_delay"])
def test_fmu_state_carries_the_estimator(t_state, extra):
    """A state taken while the response is in transit (observer held), after the estimate was made, or while
    delay_refine sums its window (the delay timed before the restore point, refit after it), restored into a
    fresh instance, continues bit-identically, estimate included."""
    plant = Fmu("GlueDosingPlant", name="plant").init(dead_time=3.2, disturbance=1)
    ctrl = initialized_controller("HgoSmcDsc", {**ESTIMATING, **extra}, 0.0, 10.0)
    n0 = int(round(t_state / H))
    _step(ctrl, plant, 0.0, n0)
    p_state = plant.fmu.getFMUstate()
    blob = ctrl.fmu.serializeFMUstate(ctrl.fmu.getFMUstate())
    first = _step(ctrl, plant, t_state, 500)
    assert abs(first[-1][1] - 3.2) <= H                 # the run went through the estimate
    if extra:                            # timed before the restore point, refit after it: inside the window
        assert first[0][1] != NOMINAL_DELAY and first[0][1] != first[-1][1]
    plant.fmu.setFMUstate(p_state)
    other = Fmu("HgoSmcDsc", name="other")
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(blob))
    assert _step(other, plant, t_state, 500) == first
    for inst in (other, ctrl, plant):
        inst.free()


@pytest.mark.parametrize("params, words", [
    ({"L_min": 3.0, "L_max": 2.0}, ["L_min", "L_max"]),
    ({"dead_time": 5.0}, ["dead_time", "[L_min, L_max]"]),
    ({"predictor": False}, ["delay_estimation", "predictor"]),
    ({"delay_estimation": False, "gain_estimation": True}, ["gain_estimation", "delay_estimation"]),
    ({"delay_estimation": False, "delay_refine": True}, ["delay_refine", "delay_estimation"]),
    ({"delay_refine": True, "delay_model": 1}, ["delay_refine", "delay_model = 1"]),
])
def test_bad_estimation_options_are_refused_at_initialization(params, words):
    expect_refused_at_initialization("HgoSmcDsc", {**ESTIMATING, **params}, *words)


# ---- the shipped variant against the issue's targets ------------------------------------------------

def test_the_shipped_variant_is_told_only_the_nominal_delay():
    p = scenario_variant("dead_time_10ms.toml", "HgoSmcDsc_adaptive")[1]
    assert p["delay_estimation"] is True and p["dead_time"] == NOMINAL_DELAY
    assert p["L_min"] <= 0.7 * NOMINAL_DELAY and p["L_max"] >= 1.3 * NOMINAL_DELAY


@pytest.mark.parametrize("delay", [0.7, 0.85, 1.15, 1.3])
def test_adaptive_variant_meets_the_delay_targets_of_issue_21(delay):
    """10 ms, |u| <= 200, noise, paper disturbance, the delay unknown to the controller: 2 % settling within
    L + 6.2 s, overshoot <= 2 %, sse <= 0.004, a calm drive (sd of u over the last 10 s <= 10). No controller
    settles before L + 4.56 s (the settling floor from rest, `python -m harness.tune.floor`, tests/test_floor.py).
    Where the shipped HgoSmcDsc_predictor breaks down (x0.7, x1.3) it must still beat it."""
    L = delay * NOMINAL_DELAY
    m = _metrics("dead_time_10ms.toml", [f"plant.dead_time={L!r}"])
    a = m["HgoSmcDsc_adaptive"]
    assert a["peak_u"] <= 200.0 and "diverged_at" not in a
    assert L + 4.56 <= a["settling_time"] <= L + 6.2
    assert a["overshoot"] <= 2.0 and a["sse"] <= 0.004 and a["u_sd_settled"] <= 10.0
    assert math.isfinite(a["u_travel_settled"])
    p = m["HgoSmcDsc_predictor"]
    assert not p["settling_time"] <= a["settling_time"]          # nan (never settled) counts as slower


# ---- plug flow (delay_model = 1) on the transport scenario ---------------------------------------
PIPE_VOLUME = 10.0 * NOMINAL_DELAY / 60.0            # L: 2.65 s at 10 L/min


def _transport(overrides: list[str]) -> tuple[dict, dict]:
    """metrics and recorded columns of both variants of scenarios/transport_delay.toml"""
    from harness import engine, scenario
    from harness.slaves import Pool
    from harness.results.outputs import compute_metrics
    pool = Pool()
    try:
        runs = {sc.name: engine.run(sc, pool) for sc in engine.load(ROOT / "scenarios" / "transport_delay.toml",
                                                                       overrides)}
        return ({n: compute_metrics(r) for n, r in runs.items()},
                {n: {**r.columns, "time": r.time} for n, r in runs.items()})
    finally:
        pool.close()


def test_plug_flow_estimate_finds_the_pipe_volume_and_follows_the_moving_delay():
    """Noise-free: the volume from the first response is the plant's pipe_volume to within the volume one
    sample pumps at the highest flow (2 x 15 L/min x 10 ms / 60 = 0.005 L), and once the loop is at rest the
    delay the predictor uses is the plant's V / Q (its transport_delay output) to within that volume's time."""
    _, cols = _transport(["plant.noise_sd=0.0"])
    a = cols["HgoSmcDsc_adaptive"]
    v_tol = 2 * 15.0 * H / 60.0
    assert abs(a["controller.V_hat"][-1] - PIPE_VOLUME) <= v_tol
    t = a["time"]
    for start, end, flow in [(25.0, 35.0, 5.0), (50.0, 60.0, 15.0), (75.0, 85.0, 8.0)]:
        rest = (t >= start) & (t < end)
        gap = np.abs(a["controller.L_hat"][rest] - a["plant.transport_delay"][rest])
        assert np.max(gap) <= 60.0 * v_tol / flow + 2 * H


def test_transport_scenario_edges_against_the_targets_of_issue_21():
    """Each edge to settle within its own delay V / Q_new + 6.2 s; overshoot <= 2 %; a calm drive; every edge
    before the PID's."""
    m, _ = _transport([])
    a, pid = m["HgoSmcDsc_adaptive"], m["Pid_deadtime"]
    assert a["peak_u"] <= 200.0 and a["u_sd_settled"] <= 10.0
    edges = {(e["from"], e["to"]): e for e in a["edges"][1:]}
    assert set(edges) == {(10.0, 5.0), (5.0, 15.0), (15.0, 8.0)}
    for (q0, q1), e in edges.items():
        limit = 60.0 * PIPE_VOLUME / q1 + 6.2
        assert e["overshoot"] <= 2.0
        assert e["settling_time"] <= limit
    for e, p in zip(a["edges"][1:], pid["edges"][1:]):
        assert not p["settling_time"] <= e["settling_time"]


def test_plug_flow_state_round_trip_continues_bit_identically():
    """The model-flow pipe history and the volume estimate travel in the FMU state."""
    plant_start = {"pipe_volume": PIPE_VOLUME, "converter_freq": 29.389444636081407,
                   "motor_speed": 852.2938944463608, "x1": 10.0}
    params = {**ESTIMATING, "delay_model": 1, "L_max": 8.0, "xhat1": 10.0, "ref1": 10.0}
    plant = Fmu("GlueDosingPlant", name="plant").init(**plant_start)
    ctrl = initialized_controller("HgoSmcDsc", params, 10.0, 15.0)
    _step(ctrl, plant, 0.0, 300, yd=15.0)
    p_state = plant.fmu.getFMUstate()
    blob = ctrl.fmu.serializeFMUstate(ctrl.fmu.getFMUstate())
    first = _step(ctrl, plant, 3.0, 300, yd=15.0)
    assert first[-1][2] != first[0][2]                  # the volume was estimated within the window
    plant.fmu.setFMUstate(p_state)
    other = Fmu("HgoSmcDsc", name="other")
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(blob))
    assert _step(other, plant, 3.0, 300, yd=15.0) == first
    for inst in (other, ctrl, plant):
        inst.free()


def test_a_flow_that_overflows_the_fit_restarts_the_estimate_and_keeps_states_valid():
    """libFuzzer finding (tests/fuzz/regressions/estimator_sums_overflow): a measured flow of 1e200 L/min
    while the gain is fitted overflowed the least-squares sums and the FMU refused its own state. Now the
    estimate starts again (a warning naming y), every output stays finite and the state is accepted."""
    params = {**ESTIMATING, "gain_estimation": True, "dead_time": 1.0, "L_min": 0.5, "L_max": 2.0}
    ctrl = initialized_controller("HgoSmcDsc", params, 0.0, 10.0)
    t, h = 0.0, 0.01
    for _ in range(300):    # the move (the model crosses the level at ~0.8 s), a response 1 s later, an absurd flow mid-fit
        ctrl.set(y=0.0 if t < 1.8 else (2.0 if t < 2.0 else 1e200))
        ctrl.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
    assert any("overflowed its sums" in m and "y = 1e+200" in m for _, m in ctrl.log), ctrl.log[-3:]
    assert all(np.isfinite(ctrl.get(n)) for n in ("u", "L_hat", "k_hat"))
    state = ctrl.fmu.getFMUState()
    ctrl.fmu.setFMUState(state)                # refused before the fix
    blob = ctrl.fmu.serializeFMUState(state)
    ctrl.fmu.setFMUState(ctrl.fmu.deserializeFMUState(blob))
    ctrl.free()
