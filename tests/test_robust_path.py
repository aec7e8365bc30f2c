"""Path robust over the gain interval (issue 31, controller/common/governor.c) and the options around it:
until the move's gain is measured the highest gain stays able to stop inside the band (checked against an
independent integration of the path's state), the second gain fit firms the estimate up, smooth_rescale removes
the input burst of a rescaled path, FMU states carry a hold, the options are off by default and bad ones are
refused. Noise-free runs on the delay x gain box of dead_time_10ms."""
from __future__ import annotations


import numpy as np
import pytest
import scipy.integrate

from fmuutil import Fmu, closed_loop, expect_refused_at_initialization, initialized_controller, scenario_variant

H = 1e-2
KB = 0.011733041929739355                 # GlueDosingPlant's K_b (factor 1)
A0, A1, A2, G = 0.284, 1.587, 2.358, 0.02899  # the controller's model (eq. 15/16)


ESTIMATING = {**scenario_variant("dead_time_10ms.toml", "HgoSmcDsc_adaptive")[1], "gain_estimation": True}
BOX = {**ESTIMATING, "traj_robust": True, "gain_refit": 1.0, "smooth_rescale": True, "gain_max_fit": 1.05}


def _run(delay: float, kb: float, ctrl: dict, stop: float = 12.0, record=("u_ref", "ref1", "ref2", "ref3", "k_hat"),
         plant: dict | None = None):
    """The closed loop at dead time `delay` and K_b x `kb` (more plant parameters in `plant`: noise, disturbance)."""
    return closed_loop("HgoSmcDsc", stop, H, plant_params={"dead_time": delay, "K_b": kb * KB, **(plant or {})},
                       ctrl_params=ctrl, record=record)


def stopping_peak(state: np.ndarray, k: float, u_brake: float) -> float:
    """Independent of the FMU: the peak of r of r''' = -a0 r - a1 r' - a2 r'' + k G u from `state` (r, r', r'')
    under the constant braking input, by scipy's adaptive integrator, until r' turns negative."""
    def f(_t, x):
        return [x[1], x[2], -A0 * x[0] - A1 * x[1] - A2 * x[2] + k * G * u_brake]
    turn = lambda _t, x: x[1]                                    # noqa: E731
    turn.terminal, turn.direction = True, -1
    sol = scipy.integrate.solve_ivp(f, (0.0, 30.0), state, events=turn, rtol=1e-10, atol=1e-12, max_step=0.01)
    return float(max(np.max(sol.y[0]), state[0]))


@pytest.mark.slow
@pytest.mark.parametrize("factor", [1.0, 1.3])
def test_until_the_gain_is_measured_the_highest_gain_can_always_stop_inside_the_band(factor):
    """From rest at 0 to 10 L/min, the plant at K_b x 0.85: at every sample before the first gain fit the path
    state scaled by gain_max = 1.15 (the flow a 1.15 plant would have under the same input) stops below
    (1 + traj_margin) x 10 under full braking. Without traj_robust the same path passes it by percent."""
    L, limit = factor * 2.65, 1.01 * 10.0                   # traj_margin at its default, 0.01
    peaks = {}
    for robust in (True, False):
        r = _run(L, 0.85, {**BOX, "traj_robust": robust}, stop=L + 2.0)
        before = r["k_hat"] == 1.0
        states = np.column_stack([r["ref1"], r["ref2"], r["ref3"]])[before][::10]
        peaks[robust] = max(stopping_peak(1.15 * s, 1.15, -BOX["traj_u_max"]) for s in states)
    assert peaks[True] <= limit + 1e-3
    assert peaks[False] > limit + 0.2


def test_the_governor_keeps_the_high_gain_plant_inside_the_band_and_brakes_bang_bang():
    """At the long delay with K_b x 1.15 the measured flow never passes 10.2 L/min (2 %), while the same
    controller without traj_robust overshoots by more than 5 %; the path's input while the governor holds is
    the full braking input (bang-bang, as the floor programme's shared input)."""
    robust = _run(3.445, 1.15, BOX)
    free = _run(3.445, 1.15, {**BOX, "traj_robust": False})
    assert np.max(robust["y"]) <= 10.2
    assert np.max(free["y"]) > 10.5
    early = robust["time"] < 3.445
    held = robust["u_ref"][early] < 0.0
    assert np.any(held) and np.allclose(robust["u_ref"][early][held], -BOX["traj_u_max"])


def test_the_second_fit_comes_gain_refit_after_the_first_and_keeps_the_gain():
    """Noise-free (L x 0.7, K_b x 1.15) the first fit is within 1 % of the K_b factor (test_delay_estimation);
    the refit comes gain_refit later, one sample either way, and stays within 1 % of it."""
    r = _run(1.855, 1.15, BOX, stop=8.0)
    changes = r["time"][1:][np.diff(r["k_hat"]) != 0.0]
    assert len(changes) == 2
    assert abs(changes[1] - changes[0] - BOX["gain_refit"]) <= 1.5 * H
    assert abs(r["k_hat"][-1] - 1.15) <= 0.01 * 1.15


SUMS = {**BOX, "refit_sums": True, "gain_refit": 0.5, "refit_count": 2}


def test_refit_sums_fits_again_every_gain_refit_on_the_whole_response():
    """refit_sums with refit_count = 2: three fits, gain_refit apart (one sample either way); noise-free the last,
    on the response since it arrived (1.5 s), is within 0.5 % of the plant's K_b factor."""
    for delay, kb in ((1.855, 1.15), (3.445, 0.85)):
        r = _run(delay, kb, SUMS, stop=delay + 4.0)
        changes = r["time"][1:][np.diff(r["k_hat"]) != 0.0]
        assert len(changes) == 3
        assert np.all(np.abs(np.diff(changes) - SUMS["gain_refit"]) <= 1.5 * H)
        assert abs(r["k_hat"][-1] - kb) <= 0.005 * kb


def test_smooth_rescale_removes_the_input_burst_of_the_rescaled_path():
    """When the gain fit rescales the path (K_b x 1.15, L x 0.7), the DSC filter x2d lags the path's new r' by
    tau2, and the law answers the jump with the opposite bound; moving x2d with the path keeps u near the path's
    input u_ref over the 0.1 s after the fit."""
    def burst(smooth: bool) -> float:
        r = _run(1.855, 1.15, {**BOX, "smooth_rescale": smooth, "traj_robust": False, "gain_refit": 0.0},
                 stop=5.0)
        fit = np.argmax(r["k_hat"] != 1.0)
        window = slice(fit, fit + 10)
        return float(np.max(np.abs(r["u"][window] - r["u_ref"][window])))
    assert burst(False) > 200.0
    assert burst(True) < 20.0


def test_new_options_off_are_bit_identical_to_not_mentioning_them():
    """traj_robust, gain_refit, smooth_rescale and refit_sums off leave the gain-estimating loop as it was, whatever the
    parameters that only they read (gain_max, gain_max_fit, traj_margin, traj_lookahead, refit_count)."""
    a = _run(2.65, 1.0, ESTIMATING, stop=5.0, record=("u_ref",))
    b = _run(2.65, 1.0, {**ESTIMATING, "traj_robust": False, "gain_refit": 0.0, "smooth_rescale": False,
                         "gain_max": 1.4, "gain_max_fit": 1.2, "traj_margin": 0.3, "traj_lookahead": 2.0,
                         "refit_sums": False, "refit_count": 5},
             stop=5.0, record=("u_ref",))
    assert np.array_equal(a["y"], b["y"]) and np.array_equal(a["u"], b["u"])


def _step(ctrl: Fmu, plant: Fmu, t0: float, n: int) -> list[tuple[float, float]]:
    out = []
    for k in range(n):
        t = t0 + k * H
        ctrl.set(y=plant.get("y_meas"), yd=10.0)
        plant.set(u=ctrl.get("u"))
        out.append((ctrl.get("u"), ctrl.get("u_ref")))
        plant.fmu.doStep(t, H)
        ctrl.fmu.doStep(t, H)
    return out


def _restored_run(params: dict, before: int, after: int, check) -> None:
    """Run L = 3.445 s, K_b x 0.85 for `before` samples, `check` the controller there, take both states, step
    `after` samples, restore the state into a fresh controller instance and step the same again: bit-identical."""
    plant = Fmu("GlueDosingPlant", name="plant").init(dead_time=3.445, K_b=0.85 * KB)
    ctrl = initialized_controller("HgoSmcDsc", params, 0.0, 10.0)
    check(ctrl, _step(ctrl, plant, 0.0, before))
    p_state = plant.fmu.getFMUstate()
    blob = ctrl.fmu.serializeFMUstate(ctrl.fmu.getFMUstate())
    first = _step(ctrl, plant, before * H, after)
    plant.fmu.setFMUstate(p_state)
    other = Fmu("HgoSmcDsc", name="other")
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(blob))
    assert _step(other, plant, before * H, after) == first
    for inst in (other, ctrl, plant):
        inst.free()


def test_fmu_state_taken_while_the_governor_brakes_continues_bit_identically():
    """A state taken while the path holds the brake (t = 3.5 s), restored into a fresh instance, continues
    bit-identically through the fits."""
    def braking(_ctrl, out):
        assert out[-1][1] == -BOX["traj_u_max"]
    _restored_run(BOX, 350, 300, braking)


def test_fmu_state_taken_between_fits_with_refit_sums_continues_bit_identically():
    """A state taken after the second fit (t = 5.2 s: the sums go on over the first fit's candidate delays, the
    third fit is due), restored into a fresh instance, continues bit-identically through the last fit."""
    k_hat = _run(3.445, 0.85, SUMS, stop=5.2, record=("k_hat",))["k_hat"]
    assert np.count_nonzero(np.diff(k_hat)) == 2              # two fits before the state is taken
    def fitted(ctrl, _out):
        assert ctrl.get("k_hat") != 1.0
    _restored_run(SUMS, 520, 200, fitted)


def test_refit_sums_firms_the_estimate_up_under_noise():
    """Noise sd 0.01 (the scenario's), nominal plant, seeds 1-8: the last fit on the whole response since it
    arrived (1.5 s) is closer to the plant's factor 1 than the second fit over its own 0.5 s window alone (the
    least-squares variance falls with the data; measured rms 0.28 % against 1.05 %)."""
    def rms(ctrl: dict) -> float:
        errors = []
        for seed in range(1, 9):
            r = _run(2.65, 1.0, ctrl, stop=6.0, record=("k_hat",),
                     plant={"noise_sd": 0.01, "noise_period": H, "noise_seed": seed})
            errors.append(r["k_hat"][-1] - 1.0)
        return float(np.sqrt(np.mean(np.square(errors))))
    assert rms(SUMS) < 0.7 * rms({**SUMS, "refit_sums": False})


@pytest.mark.parametrize("params, words", [
    ({"gain_estimation": False}, ["traj_robust", "gain_estimation"]),
    ({"traj_shape": 0}, ["traj_robust", "traj_shape = 1"]),
    ({"traj_caution": 0.8}, ["traj_robust", "traj_caution"]),
    ({"traj_robust": False, "gain_estimation": False, "gain_refit": 1.0, "smooth_rescale": False},
     ["gain_refit", "gain_estimation"]),
    ({"traj_robust": False, "gain_estimation": False, "gain_refit": 0.0}, ["smooth_rescale", "gain_estimation"]),
    ({"refit_sums": True, "gain_refit": 0.0}, ["refit_sums", "gain_refit"]),
    ({"refit_sums": True, "delay_model": 1}, ["refit_sums", "delay_model = 1"]),
])
def test_bad_robust_path_options_are_refused_at_initialization(params, words):
    expect_refused_at_initialization("HgoSmcDsc", {**BOX, **params}, *words)
