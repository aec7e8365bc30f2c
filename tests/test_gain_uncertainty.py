"""gain_sd_z (issue 31, controller/common/delay_estimator.c, gain_sd): each gain fit reports its own standard
deviation (the delay fitted with it, the residual's noise), and the path is planned for the fit plus z of them.
The deviation is checked against the spread of the fit's errors over noise seeds (an independent measure of the
same quantity), the planning against the nominal overshoot it is for, and the option's refusal. Off by default. Also the known
limit of the gain fit behind a plug-flow delay (docs/robust-control.md, "Where the estimate goes wrong")."""
from __future__ import annotations

import numpy as np

from fmuutil import closed_loop, expect_refused_at_initialization, scenario_variant
from test_robust_path import ESTIMATING, SUMS, H, _run

NOISE = {"noise_sd": 0.01, "noise_period": H, "disturbance": 1}   # the scenario's meter and disturbance
# command 14 of docs/robust-control.md without its traj_margin: command 13 with fits every 0.2 s and the response
# seen at 0.07 L/min
CARRIED = {**SUMS, "gain_refit": 0.2, "refit_count": 5, "delay_threshold": 0.07, "gain_sd_z": 1.25}


def _nominal(ctrl: dict, seed: int, stop: float) -> dict:
    return _run(2.65, 1.0, ctrl, stop=stop, record=("k_hat",), plant={"noise_seed": seed, **NOISE})


def test_the_fits_standard_deviation_is_the_spread_of_its_errors_under_noise():
    """First fit only (gain_window 0.5 s after the response, nominal plant, seeds 1-12): with z = 1 the fit moves
    up by one standard deviation, so k_hat(z = 1) - k_hat(z = 0) is the deviation the FMU computed; its mean is
    the rms of the fit's errors k_hat(z = 0) - 1 within a factor 1.6 (measured 2.48 % against 2.04 %). The
    deviation with the delay taken as known is far smaller than the spread (ratio 0.31 in a build that used it)."""
    errors, sds = [], []
    for seed in range(1, 13):
        k0 = _nominal(ESTIMATING, seed, 4.6)["k_hat"]
        k1 = _nominal({**ESTIMATING, "gain_sd_z": 1.0}, seed, 4.6)["k_hat"]
        assert np.count_nonzero(np.diff(k0)) == 1                # one fit, the same samples in both runs
        errors.append(k0[-1] - 1.0)
        sds.append(k1[-1] - k0[-1])
    assert min(sds) > 0.0
    ratio = float(np.mean(sds)) / float(np.sqrt(np.mean(np.square(errors))))
    assert 1.0 / 1.6 < ratio < 1.6


def test_planning_for_the_fits_upper_bound_keeps_the_nominal_overshoot_within_half_a_percent():
    """Nominal plant, the scenario's noise and disturbance, seeds 1-5, six fits 0.2 s apart: planned for the fit
    itself (z = 0) a later fit that revises the gain up during the final braking leaves the path unable to stop
    at yd (measured up to 0.65 %); planned for the fit + 1.25 sd the revisions go down and the overshoot stays
    <= 0.5 % (measured <= 0.35 %), the target of issue 31."""
    def overshoot(z: float, seed: int) -> float:
        y = _nominal({**CARRIED, "gain_sd_z": z}, seed, 12.0)["y"]
        return 100.0 * (float(np.max(y)) - 10.0) / 10.0
    assert max(overshoot(0.0, s) for s in range(1, 6)) > 0.5
    assert max(overshoot(1.25, s) for s in range(1, 6)) <= 0.5


def test_gain_sd_z_without_gain_estimation_is_refused_at_initialization():
    params = {**ESTIMATING, "gain_estimation": False, "gain_sd_z": 1.0}
    expect_refused_at_initialization("HgoSmcDsc", params, "gain_sd_z", "gain_estimation")


def _transport_step(plug_flow: bool) -> float:
    """The transport scenario's first step, 10 -> 5 L/min at 5 s, noise-free and without the disturbance, with the
    adaptive variant's parameters and gain_estimation: the k_hat of the step's one gain fit (plant factor 1). With
    plug_flow = False the plant has the fixed 2.65 s delay of the rest flow and the controller delay_model 0."""
    plant, ctrl = scenario_variant("transport_delay.toml", "HgoSmcDsc_adaptive")
    plant = {**plant, "noise_sd": 0.0, "disturbance": 0}
    ctrl = {**ctrl, "gain_estimation": True}
    if not plug_flow:
        plant = {**{k: v for k, v in plant.items() if k != "pipe_volume"}, "dead_time": 2.65}
        ctrl = {**ctrl, "delay_model": 0}
    r = closed_loop("HgoSmcDsc", 12.0, H, yd=lambda t: 10.0 if t < 5.0 else 5.0, plant_params=plant,
                    ctrl_params=ctrl, record=("k_hat",))
    assert np.count_nonzero(np.diff(r["k_hat"])) == 1
    return float(r["k_hat"][-1])


def test_a_plug_flow_delay_stretches_the_response_and_the_gain_fit_reads_it_as_a_low_gain():
    """A known limit (docs/robust-control.md, "Where the estimate goes wrong"): while the pump slows the delay
    grows (dL/dt = 1 - q(t) / q(t - L), about 0.5), the arriving response is stretched in time and its
    high-pass is smaller than the model's, so the fit of a plant of factor 1 is low (measured 0.777); the same
    step through a fixed delay is fitted within 0.5 % of 1."""
    assert abs(_transport_step(plug_flow=False) - 1.0) < 0.005
    assert 0.5 < _transport_step(plug_flow=True) < 0.9
