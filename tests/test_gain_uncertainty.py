"""gain_sd_z (issue 31, controller/common/delay_estimator.c, gain_sd): each gain fit reports its own standard
deviation (the delay fitted with it, the residual's noise), and the path is planned for the fit plus z of them.
The deviation is checked against the spread of the fit's errors over noise seeds (an independent measure of the
same quantity), the planning against the nominal overshoot it is for, and the option's refusal. Off by default."""
from __future__ import annotations

import numpy as np

from fmuutil import closed_loop, expect_refused_at_initialization
from test_robust_path import ESTIMATING, KB, SUMS, H

NOISE = {"noise_sd": 0.01, "noise_period": H, "disturbance": 1}   # the scenario's meter and disturbance
# command 14 of docs/robust-control.md: command 13 with fits every 0.2 s and the response seen at 0.07 L/min
CARRIED = {**SUMS, "gain_refit": 0.2, "refit_count": 5, "delay_threshold": 0.07, "gain_sd_z": 1.25}


def _nominal(ctrl: dict, seed: int, stop: float) -> dict:
    return closed_loop("HgoSmcDsc", stop, H, plant_params={"dead_time": 2.65, "K_b": KB, "noise_seed": seed,
                                                           **NOISE},
                       ctrl_params=ctrl, record=("k_hat",))


def test_the_fits_standard_deviation_is_the_spread_of_its_errors_under_noise():
    """First fit only (gain_window 0.5 s after the response, nominal plant, seeds 1-12): with z = 1 the fit moves
    up by one standard deviation, so k_hat(z = 1) - k_hat(z = 0) is the deviation the FMU computed; its mean is
    the rms of the fit's errors k_hat(z = 0) - 1 within a factor 1.6 (measured 2.48 % against 2.04 %). A
    deviation with the delay taken as known would be far smaller than the spread, one from the wrong sums larger."""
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

