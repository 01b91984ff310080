"""Point mass + J2 (axis GCRF z) against an independent integration (scipy DOP853 at tight
tolerance on a J2 right-hand side written here), plus energy, J2 secular rates and thrust
against analytic results (Vallado, Fundamentals of Astrodynamics, 4th ed., eqs. 9-41, 9-42;
Gauss' variational equation da/dt = 2 a^2 v a_t / mu)."""
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp

from interfaces.astro.constants import G0_M_S2
from interfaces.timeutil import iso_to_ns
from sim.dynamics.propagator import Propagator, SpacecraftPhysical, ThrustSpec
from interfaces.scenario_config import ForceModel, Integrator, build

CASE = yaml.safe_load(Path(__file__).resolve().parents[2].joinpath("scenarios/validation_j2.yaml").read_text(encoding="utf-8"))
SC = CASE["spacecraft"]
Y0 = np.r_[SC["r_gcrf_m"], SC["v_gcrf_m_s"], SC["mass_kg"]]
PHYS = SpacecraftPhysical(SC["mass_kg"], SC["drag_area_m2"], SC["cd"], SC["srp_area_m2"], SC["cr"])
EPOCH_NS = iso_to_ns(CASE["case"]["epoch_utc"])
G = CASE["force_model"]["gravity"]
MU, J2, RE = G["mu_m3_s2"], G["j2"], G["re_m"]


def prop(j2=J2, integrator=None):
    fm = dict(CASE["force_model"])
    fm["gravity"] = dict(G, j2=j2)
    return Propagator(build(ForceModel, fm), build(Integrator, integrator or CASE["integrator"]), EPOCH_NS, PHYS)


def rhs_j2(t, y):
    r = y[:3]
    rn = np.linalg.norm(r)
    z2 = (r[2] / rn) ** 2
    k = -1.5 * J2 * MU * RE**2 / rn**5
    a = -MU * r / rn**3 + k * r * np.array([1 - 5 * z2, 1 - 5 * z2, 3 - 5 * z2])
    return np.r_[y[3:], a]


def elements(y):
    r, v = y[:3], y[3:6]
    h = np.cross(r, v)
    rn, vn = np.linalg.norm(r), np.linalg.norm(v)
    a = 1.0 / (2.0 / rn - vn**2 / MU)
    e_vec = np.cross(v, h) / MU - r / rn
    n_vec = np.cross([0.0, 0.0, 1.0], h)
    raan = np.arctan2(n_vec[1], n_vec[0])
    argp = np.arctan2(np.dot(np.cross(n_vec, e_vec), h) / np.linalg.norm(h), np.dot(n_vec, e_vec))
    inc = np.arccos(h[2] / np.linalg.norm(h))
    return a, np.linalg.norm(e_vec), inc, raan, argp


def test_j2_one_day_vs_scipy_dop853():
    y1, _ = prop().propagate(0.0, Y0, 86400.0)
    ref = solve_ivp(rhs_j2, (0.0, 86400.0), Y0[:6], method="DOP853", rtol=1e-13, atol=1e-9)
    d = np.linalg.norm(y1[:3] - ref.y[:3, -1])
    print(f"J2-only vs scipy DOP853 (rtol 1e-13): {d * 1e3:.2f} mm after 1 day")
    assert d < 0.1  # issue 3: <= 0.1 m after 1 day


def test_two_body_energy_drift():
    y1, _ = prop(j2=0.0).propagate(0.0, Y0, 7 * 86400.0)

    def energy(y):
        return 0.5 * np.dot(y[3:6], y[3:6]) - MU / np.linalg.norm(y[:3])

    rel = abs(energy(y1) - energy(Y0)) / abs(energy(Y0))
    print(f"two-body relative energy drift over 7 days: {rel:.2e}")
    # 1e-10 relative energy = 0.7 mm of semi-major axis: far below the metre-level budget
    assert rel < 1e-10


def _ecc_pq(y):
    """Eccentricity vector in the node frame (P along the ascending node, Q 90 deg ahead)."""
    r, v = y[:3], y[3:6]
    h = np.cross(r, v)
    e_vec = np.cross(v, h) / MU - r / np.linalg.norm(r)
    n_hat = np.cross([0.0, 0.0, 1.0], h)
    n_hat /= np.linalg.norm(n_hat)
    q_hat = np.cross(h / np.linalg.norm(h), n_hat)
    return np.dot(e_vec, n_hat), np.dot(e_vec, q_hat)


def test_j2_secular_node_and_perigee_rates():
    a_guess = elements(Y0)[0]
    period = 2 * np.pi * np.sqrt(a_guess**3 / MU)
    n_orb, per = 150, 64
    t = np.arange(n_orb * per + 1) * (period / per)
    p = prop()
    _, s = p.propagate(0.0, Y0, t[-1], sample_times_s=t)
    el = np.array([elements(y) for y in s])
    pq = np.array([_ecc_pq(y) for y in s])
    # average over whole orbits: removes the short-period J2 terms (frequencies n, 2n, 3n)
    tk = t[:-1].reshape(n_orb, per).mean(axis=1)
    raan_k = np.unwrap(el[:-1, 3]).reshape(n_orb, per).mean(axis=1)
    pk = pq[:-1, 0].reshape(n_orb, per).mean(axis=1)
    qk = pq[:-1, 1].reshape(n_orb, per).mean(axis=1)
    argp_k = np.unwrap(np.arctan2(qk, pk))
    rate_raan = np.polyfit(tk, raan_k, 1)[0]
    rate_argp = np.polyfit(tk, argp_k, 1)[0]
    a = el[:, 0].mean()
    e = np.hypot(pk, qk).mean()
    inc = el[:, 2].mean()
    n = np.sqrt(MU / a**3)
    p_sl = a * (1 - e**2)
    k = 1.5 * n * J2 * (RE / p_sl) ** 2
    ana_raan = -k * np.cos(inc)
    ana_argp = k * (2.0 - 2.5 * np.sin(inc) ** 2)
    day_deg = 86400.0 * 180.0 / np.pi
    print(f"RAAN rate {rate_raan * day_deg:.4f} vs {ana_raan * day_deg:.4f} deg/day; "
          f"argp rate {rate_argp * day_deg:.4f} vs {ana_argp * day_deg:.4f} deg/day")
    # First-order secular theory evaluated with osculating-average a, e, i: the mean-vs-
    # osculating offset of a (~3 km, O(J2)) and O(J2^2) terms limit the match to ~0.5 %
    # (mission-physics notes: -6.117 and +8.792 deg/day)
    assert abs(rate_raan - ana_raan) < 0.01 * abs(ana_raan)
    assert abs(rate_argp - ana_argp) < 0.02 * abs(ana_argp)


def test_along_track_burn_vs_gauss():
    p = prop(j2=0.0)
    spec = ThrustSpec(axis=1, sign=+1, thrust_n=6e-3, isp_s=100.0)
    dur = 900.0
    y1, _ = p.propagate(0.0, Y0, dur, thrust=spec)
    a0 = elements(Y0)[0]
    a1 = elements(y1)[0]
    dv = spec.isp_s * G0_M_S2 * np.log(Y0[6] / y1[6])   # rocket equation
    v = np.linalg.norm(Y0[3:6])
    gauss = 2 * a0**2 * v * dv / MU
    print(f"da = {a1 - a0:.3f} m, Gauss {gauss:.3f} m, dv {dv:.4f} m/s")
    assert abs((a1 - a0) - gauss) < 0.01 * abs(gauss)     # issue 3: < 1 %
    # mass flow F / (Isp g0) exactly
    assert y1[6] == pytest.approx(Y0[6] - spec.thrust_n / (spec.isp_s * G0_M_S2) * dur, rel=1e-12)
