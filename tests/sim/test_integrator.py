"""The compiled DOP853 step against scipy.integrate.DOP853 (the reference implementation of the
same method, Hairer & Wanner's dop853), on the validation force model."""
from pathlib import Path

import numpy as np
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
