"""Plant options: transport delay, converter limits, ramp, dead zone, sensor noise, random disturbance."""
import numpy as np
import pytest
from scipy import signal
from scipy.linalg import expm

from fmuutil import run_cs

G, A = 0.02899, [1.0, 2.358, 1.587, 0.284]


def test_dead_time_is_an_exact_shift():
    h, td = 0.01, 2.65                      # eq. 14's delay, a multiple of h
    base = run_cs("GlueDosingPlant", 15.0, h, ["y"], inputs={"u": lambda t: 98.0})
    late = run_cs("GlueDosingPlant", 15.0, h, ["y", "x2"], inputs={"u": lambda t: 98.0},
                  params={"dead_time": td})
    k = int(round(td / h))
    np.testing.assert_allclose(late["y"][k:], base["y"][:-k], rtol=1e-12, atol=1e-14)
    assert np.all(late["y"][:k] == 0.0)
    # the derivative outputs describe the undelayed flow x1
    _, dy = signal.step(signal.lti([98 * G, 0.0], A), T=late["time"])
    np.testing.assert_allclose(late["x2"], dy, rtol=1e-7, atol=1e-9)


def test_dead_time_between_samples_interpolates():
    h, td = 0.01, 0.5055                    # not a multiple of the 1e-3 sub-steps: linear interpolation
    late = run_cs("GlueDosingPlant", 5.0, h, ["y"], inputs={"u": lambda t: 98.0}, params={"dead_time": td})
    ss = signal.lti([98 * G], A).to_ss()
    ainv_b = np.linalg.solve(ss.A, ss.B)
    ref = [(ss.C @ (expm(ss.A * max(t - td, 0.0)) - np.eye(3)) @ ainv_b).item() for t in late["time"]]
    # linear interpolation between the 1e-3 s sub-step samples: error <= h^2/8 max|y''| ~ 1e-7
    np.testing.assert_allclose(late["y"], ref, rtol=0, atol=1e-6)


def test_range_limit_holds_converter_frequency():
    r = run_cs("GlueDosingPlant", 30.0, 0.01, ["converter_freq", "y"], inputs={"u": lambda t: 200.0},
               params={"limit_range": True, "f_max": 20.0})
    # K_v u = 60 Hz is clamped to 20 Hz from the start: the lag of eq. 8 towards 20 Hz
    np.testing.assert_allclose(r["converter_freq"], 20.0 * (1 - np.exp(-r["time"] / 3.50663611152246)),
                               rtol=1e-9, atol=1e-12)
    assert r["converter_freq"].max() <= 20.0


def test_rate_limit_gives_the_ramp_of_the_acceleration_time():
    # K_v u = 30 Hz; unlimited, the lag starts at 30/3.507 = 8.6 Hz/s; the limit is f_nom/t_acc = 5 Hz/s
    # while (30 - f)/T_v > 5, i.e. up to f = 12.47 Hz at t = 2.49 s, the frequency is the ramp 5 t
    r = run_cs("GlueDosingPlant", 2.0, 0.01, ["converter_freq"], inputs={"u": lambda t: 100.0},
               params={"limit_rate": True, "f_nom": 50.0, "t_acc": 10.0})
    np.testing.assert_allclose(r["converter_freq"], 5.0 * r["time"], rtol=1e-9, atol=1e-12)


def test_dead_zone_removes_small_signals():
    dz = 5.0
    small = run_cs("GlueDosingPlant", 5.0, 0.01, ["y"], inputs={"u": lambda t: 4.0}, params={"dead_zone": dz})
    assert np.all(small["y"] == 0.0)
    big = run_cs("GlueDosingPlant", 5.0, 0.01, ["y"], inputs={"u": lambda t: 15.0}, params={"dead_zone": dz})
    ref = run_cs("GlueDosingPlant", 5.0, 0.01, ["y"], inputs={"u": lambda t: 10.0})
    np.testing.assert_allclose(big["y"], ref["y"], rtol=1e-12)
    neg = run_cs("GlueDosingPlant", 5.0, 0.01, ["y"], inputs={"u": lambda t: -15.0}, params={"dead_zone": dz})
    np.testing.assert_allclose(neg["y"], -ref["y"], rtol=1e-12)


def _noise(seed, sd=0.01):
    r = run_cs("GlueDosingPlant", 20.0, 0.01, ["y", "y_meas"], inputs={"u": lambda t: 50.0},
               params={"noise_sd": sd, "noise_seed": seed, "noise_period": 0.01})
    return r["y_meas"] - r["y"]


def test_sensor_noise_is_seeded_and_has_the_declared_sd():
    a, b, c = _noise(7), _noise(7), _noise(8)
    np.testing.assert_array_equal(a, b)
    assert np.corrcoef(a, c)[0, 1] < 0.1
    # 2001 samples: sd within ~4 standard errors (1.6 %), mean within 4 sd/sqrt(n)
    assert np.std(a) == pytest.approx(0.01, rel=0.07)
    assert abs(np.mean(a)) < 4 * 0.01 / np.sqrt(a.size)


def test_noise_is_off_by_default_and_y_unaffected():
    r = run_cs("GlueDosingPlant", 5.0, 0.01, ["y", "y_meas"], inputs={"u": lambda t: 50.0})
    np.testing.assert_array_equal(r["y"], r["y_meas"])
    noisy = run_cs("GlueDosingPlant", 5.0, 0.01, ["y"], inputs={"u": lambda t: 50.0}, params={"noise_sd": 1.0})
    np.testing.assert_array_equal(r["y"], noisy["y"])


def test_random_disturbance_is_seeded_held_and_bounded():
    p = {"disturbance": 2, "d_amplitude": 0.2, "d_period": 0.1, "d_seed": 3}
    a = run_cs("GlueDosingPlant", 10.0, 0.01, ["D"], params=p)
    b = run_cs("GlueDosingPlant", 10.0, 0.01, ["D"], params=p)
    c = run_cs("GlueDosingPlant", 10.0, 0.01, ["D"], params={**p, "d_seed": 4})
    np.testing.assert_array_equal(a["D"], b["D"])
    assert not np.array_equal(a["D"], c["D"])
    assert np.all(np.abs(a["D"]) <= 0.2)
    held = a["D"].reshape(-1)[:1000].reshape(100, 10)        # 10 samples per 0.1 s hold period
    assert np.all(held == held[:, :1])
    assert np.std(a["D"]) == pytest.approx(0.2 / np.sqrt(3), rel=0.25)   # uniform: sd = A / sqrt(3), 100 draws
