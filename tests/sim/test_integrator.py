"""The compiled DOP853 step against scipy.integrate.DOP853 (the reference implementation of the
same method, Hairer & Wanner's dop853), on the validation force model."""
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.integrate import DOP853
from scipy.integrate._ivp import dop853_coefficients as scipy_tableau

from interfaces.scenario_config import ForceModel, Integrator, build
from interfaces.timeutil import iso_to_ns
from sim.dynamics import dop853_tableau, integrator
from sim.dynamics.propagator import Propagator, SpacecraftPhysical
from sim.forces.composite import derivative

ROOT = Path(__file__).resolve().parents[2]
CASE = yaml.safe_load((ROOT / "scenarios" / "validation_full.yaml").read_text(encoding="utf-8"))
SC = CASE["spacecraft"]
Y0 = np.r_[SC["r_gcrf_m"], SC["v_gcrf_m_s"], SC["mass_kg"]]
PHYS = SpacecraftPhysical(SC["mass_kg"], SC["drag_area_m2"], SC["cd"], SC["srp_area_m2"], SC["cr"])


def test_tableau_is_scipys():
    for name in ("C", "A", "B", "E3", "E5", "D"):
        np.testing.assert_array_equal(getattr(dop853_tableau, name), getattr(scipy_tableau, name), err_msg=name)
    assert dop853_tableau.N_STAGES == scipy_tableau.N_STAGES == 12


def test_one_step_equals_scipy_dop853():
    prop = Propagator(build(ForceModel, CASE["force_model"]), build(Integrator, CASE["integrator"]),
                      iso_to_ns(CASE["case"]["epoch_utc"]), PHYS)
    t0, h = 600.0, 120.0
    prop.env.ensure(t0 + h)
    env = prop.kernel_env()

    def f(t, y):
        dy = np.empty(7)
        derivative(t, np.ascontiguousarray(y), dy, *env)
        return dy

    K = np.zeros((16, 7))
    y_new, ystage = np.empty(7), np.empty(7)
    with prop.atmosphere.lock:
        prop.atmosphere.activate()   # the drag model's switches, as propagate() selects them
        K[0] = f(t0, Y0)
        integrator._rk_step(t0, Y0, h, K, y_new, ystage, env)
        F = np.zeros((7, 7))
        integrator._dense(t0, Y0, h, y_new, K, F, ystage, env)
        mid = np.empty(7)
        integrator._dense_eval(t0, h, Y0, F, t0 + 0.37 * h, mid)
        # scipy: one accepted step of exactly h (loose tolerances so that the first step is kept)
        ref = DOP853(f, t0, Y0, t0 + h, first_step=h, max_step=h, rtol=1e-3, atol=1e6)
        ref.step()
        ref_mid = ref.dense_output()(t0 + 0.37 * h)
    assert ref.t == t0 + h
    # same tableau, same arithmetic up to summation order: measured 1 ulp (9.3e-10 m of 6.8e6 m,
    # 9e-13 m/s; dense output 2.3e-10 m); allowed ~10 ulp
    np.testing.assert_allclose(y_new[:3], ref.y[:3], rtol=0, atol=1e-8)
    np.testing.assert_allclose(y_new[3:6], ref.y[3:6], rtol=0, atol=1e-11)
    np.testing.assert_allclose(mid[:6], ref_mid[:6], rtol=0, atol=1e-8)
    # the step moved the state by ~900 km: the comparison is not trivially of the start state
    assert np.linalg.norm(y_new[:3] - Y0[:3]) > 5e5


def test_hermite_reproduces_a_degree_8_polynomial():
    # Hermite interpolation on three triple nodes is exact for polynomials of degree <= 8:
    # position, and velocity from its derivative, at any point of the step (analytic property)
    rng = np.random.default_rng(7)
    # (the integrator uses it only with h_prev >= 0.3 h: closer nodes are ill-conditioned)
    for h, h_prev in ((150.0, 150.0), (120.0, 40.0), (30.0, 300.0)):
        t = 1000.0
        t_p, t_new = t - h_prev, t + h
        coef = rng.normal(size=(3, 9)) * np.array([1e6 / 300.0**k for k in range(9)])

        def state(s):
            x = s - t
            r = np.array([np.polyval(c[::-1], x) for c in coef])
            v = np.array([np.polyval(np.polyder(c[::-1]), x) for c in coef])
            a = np.array([np.polyval(np.polyder(c[::-1], 2), x) for c in coef])
            return np.r_[r + 7e6, v, 500.0 - 1e-5 * x], np.r_[v, a, -1e-5]

        (y_p, f_p), (y, f), (y_new, f_new) = state(t_p), state(t), state(t_new)
        Q = np.zeros((9, 3))
        integrator._hermite3(t, h, t_p, y_p, f_p, y, f, y_new, f_new, Q)
        out = np.empty(7)
        for s in t + h * np.array([0.1, 0.37, 0.5, 0.93]):
            integrator._hermite3_eval(t, h, t_p, y, y_new, Q, s, out)
            exact, _ = state(s)
            # float rounding of ~1e6 m displacements only
            np.testing.assert_allclose(out[:3], exact[:3], rtol=0, atol=1e-7)
            np.testing.assert_allclose(out[3:6], exact[3:6], rtol=1e-10, atol=1e-9)
            assert out[6] == pytest.approx(exact[6], rel=1e-14)   # mass: linear, exact


def test_hermite_samples_match_the_dense_output_on_the_same_steps():
    # A day of the validation orbit with the full model (~16 shadow boundaries, so steps
    # next to switches, which fall back to the dense output): the sampling never changes the
    # steps (same end state, bit for bit), and the degree-8 Hermite polynomial of the step ends
    # agrees with DOP853's 7th-order dense output far inside the truth's budget (0.1 m after a
    # day, issue 3): under 1 mm, and in velocity under 1 mm times the frequency of the field's
    # highest degree (20 n: the terms that limit any polynomial over a ~150 s step)
    fm, integ = build(ForceModel, CASE["force_model"]), build(Integrator, CASE["integrator"])
    ts = np.arange(0.0, 86400.0, 60.0) + 7.5
    runs = {}
    for dense in (False, True):
        p = Propagator(fm, integ, iso_to_ns(CASE["case"]["epoch_utc"]), PHYS)
        p.dense_samples = dense
        runs[dense] = (*p.propagate(0.0, Y0, 86400.0, sample_times_s=ts), p)
    (y_h, s_h, p_h), (y_d, s_d, p_d) = runs[False], runs[True]
    assert np.array_equal(y_h, y_d) and p_h.n_steps == p_d.n_steps and p_h.n_events >= 12
    assert p_h.n_fev < p_d.n_fev - 2 * p_h.n_steps    # ~3 force evaluations saved per step
    n = np.sqrt(p_h.mu_m3_s2 / np.linalg.norm(Y0[:3]) ** 3)   # mean motion (rad/s), near enough
    dr = np.linalg.norm(s_h[:, :3] - s_d[:, :3], axis=1)
    dv = np.linalg.norm(s_h[:, 3:6] - s_d[:, 3:6], axis=1)
    print(f"Hermite vs dense output: position max {dr.max() * 1e3:.3f} mm, velocity max {dv.max() * 1e6:.2f} um/s")
    assert dr.max() < 1e-3
    assert dv.max() < 1e-3 * 20 * n
    assert (dr > 0).sum() > len(ts) / 2   # most samples really came from the Hermite polynomial
