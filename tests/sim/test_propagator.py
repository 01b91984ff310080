"""Propagator API (its configuration is checked by interfaces.scenario_config): determinism, splitting, samples, thrust, illumination."""
from pathlib import Path

import numpy as np
import pytest
import yaml

from interfaces.timeutil import iso_to_ns
from sim.dynamics.propagator import Propagator, SpacecraftPhysical, ThrustSpec
from interfaces.scenario_config import ForceModel, Integrator, build

ROOT = Path(__file__).resolve().parents[2]
CASE = yaml.safe_load((ROOT / "scenarios" / "validation_full.yaml").read_text(encoding="utf-8"))
SC = CASE["spacecraft"]
Y0 = np.r_[SC["r_gcrf_m"], SC["v_gcrf_m_s"], SC["mass_kg"]]
PHYS = SpacecraftPhysical(SC["mass_kg"], SC["drag_area_m2"], SC["cd"], SC["srp_area_m2"], SC["cr"])
EPOCH = iso_to_ns(CASE["case"]["epoch_utc"])


def make(fm=None, integ=None):
    return Propagator(build(ForceModel, fm or CASE["force_model"]), build(Integrator, integ or CASE["integrator"]),
                      EPOCH, PHYS)


def test_identical_calls_identical_results():
    p = make()
    a, _ = p.propagate(0.0, Y0, 5000.0)
    make().propagate(0.0, Y0, 20000.0)   # other work in between, other instance
    b, _ = p.propagate(0.0, Y0, 5000.0)
    assert np.array_equal(a, b)


def test_split_calls_agree():
    p = make()
    one, _ = p.propagate(0.0, Y0, 86400.0)
    y = Y0
    for t0 in np.arange(0.0, 86400.0, 3600.0):
        y, _ = p.propagate(t0, y, t0 + 3600.0)
    # restarting every hour only changes the integration error (mm level at tol 1e-12)
    assert np.linalg.norm(one[:3] - y[:3]) < 0.02


def test_samples_as_accurate_as_stops():
    p = make()
    ts = np.array([1234.5, 60.0, 86000.0, 40000.25])
    _, s = p.propagate(0.0, Y0, 86400.0, sample_times_s=ts)
    for t, row in zip(ts, s):
        stop, _ = p.propagate(0.0, Y0, t)
        # DOP853 7th-order dense output vs integrating to the time: same error level (< 5 mm)
        assert np.linalg.norm(row[:3] - stop[:3]) < 5e-3


def test_sample_outside_interval_rejected():
    with pytest.raises(ValueError, match="sample_times_s"):
        make().propagate(0.0, Y0, 100.0, sample_times_s=np.array([200.0]))


def test_thrust_mass_flow_and_direction():
    p = make()
    spec = ThrustSpec(axis=2, sign=-1, thrust_n=6e-3, isp_s=100.0)
    ts = np.arange(7.0, 600.0, 60.0)
    y_burn, s_burn = p.propagate(0.0, Y0, 600.0, thrust=spec, sample_times_s=ts)
    y_free, _ = p.propagate(0.0, Y0, 600.0)
    mdot = 6e-3 / (100.0 * 9.80665)
    assert y_burn[6] == pytest.approx(Y0[6] - mdot * 600.0, rel=1e-12)
    # constant thrust: the mass is linear in time at every sample too
    np.testing.assert_allclose(s_burn[:, 6], Y0[6] - mdot * ts, rtol=1e-12, atol=0)
    h = np.cross(Y0[:3], Y0[3:6])
    dv = y_burn[3:6] - y_free[3:6]
    # -W burn: velocity change anti-parallel to the orbit normal; Hill's cross-track equation
    # gives |dv_W| = (F/m) sin(nT)/n (0.836 m/s here; 0.9 m/s without the orbit's rotation),
    # to ~1 % (mass decrease 0.015 %, eccentricity 0.002, J2/drag differential effects)
    assert np.dot(dv, h) / (np.linalg.norm(dv) * np.linalg.norm(h)) < -0.99
    n = np.sqrt(3.986004415e14 / 6925.68e3**3)
    assert np.linalg.norm(dv) == pytest.approx(1.5e-3 * np.sin(n * 600.0) / n, rel=0.01)


def test_illumination():
    p = make()
    nu, s_hat = p.illumination(0.0, Y0[:3])
    assert 0.0 <= nu <= 1.0 and np.linalg.norm(s_hat) == pytest.approx(1.0)
    # opposite the Sun at LEO radius: umbra
    nu_night, _ = p.illumination(0.0, -7.0e6 * s_hat)
    assert nu_night == 0.0
    nu_day, _ = p.illumination(0.0, 7.0e6 * s_hat)
    assert nu_day == 1.0


def test_illumination_batch_equals_the_single_sample_call_bit_for_bit():
    p = make()
    _, s = p.propagate(0.0, Y0, 86400.0, sample_times_s=np.arange(0.0, 86400.0, 60.0))
    ts = np.arange(0.0, 86400.0, 60.0)
    nu, s_hat = p.illumination_batch(ts, s[:, :3])
    assert 0.0 < nu.mean() < 1.0  # the day holds sunlit and shadowed samples
    for k in range(ts.size):
        nu_k, s_k = p.illumination(ts[k], s[k, :3])
        assert nu[k] == nu_k and np.array_equal(s_hat[k], s_k)
