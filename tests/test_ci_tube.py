"""The tolerance tube (harness/testing/tube.py) against hand-made signals with known answers."""
from __future__ import annotations

import numpy as np
import pytest

from harness.testing.tube import compare, envelope


def _step_reference(at: float = 5.0, dt: float = 0.01, stop: float = 10.0):
    """A unit step at `at`, sampled every dt, the jump as two rows at one time (cross-check CSV style)."""
    t = np.round(np.arange(0.0, stop + dt / 2, dt), 10)
    k = int(np.searchsorted(t, at))
    t_ref = np.insert(t, k, at)
    y_ref = np.where(np.arange(len(t_ref)) > k, 1.0, 0.0)       # row k: 0 at t = at, row k + 1: 1 at t = at
    return t_ref, y_ref


def _step_result(at: float, dt: float = 0.001, stop: float = 10.0):
    t = np.round(np.arange(0.0, stop + dt / 2, dt), 10)
    return t, (t >= at - 1e-12).astype(float)


def test_step_shifted_by_less_than_time_tol_passes():
    t_ref, y_ref = _step_reference()
    t, y = _step_result(5.035)                                   # 35 ms late
    r = compare(t, y, t_ref, y_ref, abs_tol=1e-3, time_tol=0.05)
    assert r.passed and r.n_outside == 0
    assert r.max_deviation == pytest.approx(1.0)                 # against the plain reference it is a full step


def test_step_shifted_by_more_than_time_tol_fails_at_the_known_rows():
    t_ref, y_ref = _step_reference()
    t, y = _step_result(5.035)
    r = compare(t, y, t_ref, y_ref, abs_tol=1e-3, time_tol=0.01)
    # rows whose +-10 ms window holds only the high level while the result is still low: t = 5.02 and 5.03
    # (5.01's window reaches back to the low row at 5.00; at 5.04 the result has stepped)
    assert not r.passed
    assert sorted(np.round(r.time[r.outside], 6)) == [5.02, 5.03]
    excess, at, value, lower, upper = r.worst()
    assert value == 0.0 and lower == pytest.approx(1 - 1e-3) and excess == pytest.approx(1 - 1e-3)


def test_early_step_fails_symmetrically():
    t_ref, y_ref = _step_reference()
    t, y = _step_result(4.965)                                   # 35 ms early
    assert compare(t, y, t_ref, y_ref, abs_tol=1e-3, time_tol=0.05).passed
    r = compare(t, y, t_ref, y_ref, abs_tol=1e-3, time_tol=0.01)
    assert sorted(np.round(r.time[r.outside], 6)) == [4.97, 4.98]


def test_scaled_signal_inside_and_outside_the_relative_tolerance():
    t_ref = np.linspace(0, 10, 1001)
    y_ref = np.sin(t_ref) + 2.0                                   # 1 .. 3, never 0
    assert compare(t_ref, 1.005 * y_ref, t_ref, y_ref, rel_tol=0.01).passed
    r = compare(t_ref, 1.02 * y_ref, t_ref, y_ref, rel_tol=0.01)
    assert r.n_outside == len(t_ref)                              # 2 % > 1 % everywhere
    excess, at, *_ = r.worst()
    assert excess == pytest.approx(0.01 * 3.0, rel=1e-3)          # largest at the maximum 3
    assert at == pytest.approx(np.pi / 2, abs=0.01)


def test_absolute_tolerance_offset():
    t = np.linspace(0, 1, 101)
    assert compare(t, t + 0.009, t, t, abs_tol=0.01).passed
    assert not compare(t, t + 0.011, t, t, abs_tol=0.01).passed


def test_envelope_of_a_ramp_widened_in_time():
    t_ref = np.array([0.0, 1.0, 2.0])
    y_ref = np.array([0.0, 1.0, 2.0])
    lo, hi = envelope(t_ref, y_ref, 0.0, 0.0, 0.25, np.array([1.0]))
    assert lo[0] == pytest.approx(0.75) and hi[0] == pytest.approx(1.25)   # the ramp 0.25 s either side


def test_result_that_ends_early_fails():
    t_ref = np.linspace(0, 10, 11)
    r = compare(np.linspace(0, 5, 6), np.zeros(6), t_ref, np.zeros(11), abs_tol=1)
    assert not r.passed and "covers 0 .. 5 s" in r.coverage


def test_non_finite_result_is_outside():
    t = np.linspace(0, 1, 11)
    y = np.zeros(11)
    y[4] = np.nan
    r = compare(t, y, t, np.zeros(11), abs_tol=1.0)
    assert r.n_outside >= 1 and not r.passed
