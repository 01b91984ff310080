"""Tests of ground.mean_elements (Eckstein-Hechler J2..J6 mean elements).

References we did not write:
* a J2-only numerical truth (scipy DOP853, rtol 1e-12, tests/ground/ground_j2_truth.py);
* brahe 1.8 first-order Brouwer-Lyddane mean elements (test-only oracle, J2 only).

Figures measured (J2-only day, mean a = 6922.5 km, e = 8.5e-4, i = 35.008 deg):
mean a peak-to-peak 0.19 m (osculating: 6.3 km); fitted node, argument-of-latitude and
apsidal rates equal the theory's to 1e-5, 4e-8 and 6e-5 relative. Against brahe:
|da| <= 19 m (mean offset 10.6 m), |de| <= 3.4e-6, |di| <= 1.9e-5 rad. That is the
accuracy of a first-order theory: its neglected J2^2 terms are (1.5 J2 (R/a)^2)^2 ~ 2e-6,
i.e. ~15 m in a and ~1e-5 in e and i; brahe's own mean a varies by 15 m and its mean i by
1.9e-5 rad over the same J2-only day (ours: 0.19 m and 1.4e-6 rad), so the residual is
brahe's first-order truncation, not a disagreement in the theory's content.
"""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from ground import mean_elements as me
from interfaces.astro import elements as el
from ground_j2_truth import propagate_j2

F = me.J2_ONLY_EGM96
M0 = me.MeanElements(6922.5e3, 0.0008, 0.0003, np.radians(35.008), 1.0, 0.3)


@pytest.fixture(scope="module")
def j2_day():
    r0, v0 = me.mean_to_osculating(M0, F)
    t = np.arange(0.0, 86400.0 + 1.0, 60.0)
    r, v = propagate_j2(r0, v0, t, F.mu_m3_s2, F.r_ref_m, F.j2)
    return t, r, v, me.osculating_to_mean(r, v, F)


def test_mean_a_constant_over_j2_day(j2_day):
    t, r, v, mean = j2_day
    osc_a = el.cartesian_to_keplerian(r, v)["a_m"]
    assert np.ptp(osc_a) > 1000.0           # osculating a swings by kilometres (6.3 km)
    assert np.ptp(mean.a_m) <= 2.0           # issue 4 requirement; measured 0.19 m


def test_mean_elements_drift_at_secular_rates(j2_day):
    t, r, v, mean = j2_day
    first = me.MeanElements(*(x[0] for x in mean.as_tuple()))
    rates = me.secular_rates(first, F)
    slope_raan = np.polyfit(t, np.unwrap(mean.raan_rad), 1)[0]
    slope_alpha = np.polyfit(t, np.unwrap(mean.alpha_rad), 1)[0]
    slope_argp = np.polyfit(t, np.unwrap(np.arctan2(mean.ey, mean.ex)), 1)[0]
    assert slope_raan == pytest.approx(rates["raan_dot_rad_s"], rel=1e-4)
    assert slope_alpha == pytest.approx(rates["alpha_dot_rad_s"], rel=1e-6)
    assert slope_argp == pytest.approx(rates["apsidal_rate_rad_s"], rel=1e-3)
    # J2 textbook rate for comparison (Vallado eq. 9-41): within the J2^2 terms (1e-3)
    n = np.sqrt(F.mu_m3_s2 / M0.a_m ** 3)
    p = M0.a_m * (1 - 0.0008 ** 2 - 0.0003 ** 2)
    raan_dot_j2 = -1.5 * n * F.j2 * (F.r_ref_m / p) ** 2 * np.cos(M0.i_rad)
    assert rates["raan_dot_rad_s"] == pytest.approx(raan_dot_j2, rel=3e-3)
    # i and e have no secular drift under J2 alone: stay within the short-period residual
    assert np.ptp(mean.i_rad) < 5e-6          # measured 1.4e-6 rad
    assert np.ptp(mean.e) < 2e-5              # measured 8.4e-6 (an orbit-periodic J2^2 residual)
    pred = me.propagate_mean(first, t, F)
    assert np.max(np.abs(el.wrap_pi(mean.raan_rad - pred.raan_rad))) < 1e-5
    assert np.max(np.abs(el.wrap_pi(mean.alpha_rad - pred.alpha_rad))) < 2e-5
    assert np.max(np.hypot(mean.ex - pred.ex, mean.ey - pred.ey)) < 2e-5


def test_against_brahe_brouwer_lyddane(j2_day):
    brahe = pytest.importorskip("brahe")
    t, r, v, _ = j2_day
    field = me.ZonalField(brahe.GM_EARTH, brahe.R_EARTH, brahe.J2_EARTH)
    mean = me.osculating_to_mean(r, v, field)
    k = el.cartesian_to_keplerian(r, v, brahe.GM_EARTH)
    koe = np.stack([k["a_m"], k["e"], k["i_rad"], k["raan_rad"], k["argp_rad"], k["M_rad"]], axis=-1)
    epochs = [brahe.Epoch.from_gps_seconds(0.0) + float(x) for x in t]
    _, bm = brahe.states_koe_osc_to_mean(epochs, koe, brahe.MeanElementMethod.BROUWER_LYDDANE,
                                         brahe.AngleFormat.RADIANS)
    assert np.max(np.abs(bm[:, 0] - mean.a_m)) < 25.0      # m; measured 18.7
    assert np.max(np.abs(bm[:, 1] - mean.e)) < 1e-5        # measured 3.4e-6
    assert np.max(np.abs(bm[:, 2] - mean.i_rad)) < 3e-5    # rad; measured 1.9e-5
    assert np.max(np.abs(el.wrap_pi(bm[:, 3] - mean.raan_rad))) < 2e-2


def _incl():
    return st.one_of(st.floats(0.1, 1.05), st.floats(1.17, 1.95), st.floats(2.12, 3.0))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(a=st.floats(6.6e6, 8.0e6), ex=st.floats(-0.007, 0.007), ey=st.floats(-0.007, 0.007),
       i=_incl(), raan=st.floats(0.0, 2 * np.pi), alpha=st.floats(0.0, 2 * np.pi))
def test_round_trip_mean_osc_mean(a, ex, ey, i, raan, alpha):
    mean = me.MeanElements(a, ex, ey, i, raan, alpha)
    r, v = me.mean_to_osculating(mean)
    back = me.osculating_to_mean(r, v)
    assert abs(back.a_m - a) <= 1e-9 * a
    assert abs(back.ex - ex) <= 1e-9 * (1 + abs(ex))
    assert abs(back.ey - ey) <= 1e-9 * (1 + abs(ey))
    assert abs(back.i_rad - i) <= 1e-9 * 2 * np.pi
    assert abs(el.wrap_pi(back.raan_rad - raan)) <= 1e-9 * 2 * np.pi
    assert abs(el.wrap_pi(back.alpha_rad - alpha)) <= 1e-9 * 2 * np.pi


def test_batch_matches_single_and_converges_everywhere():
    rng = np.random.default_rng(5)
    n = 2000
    mean = me.MeanElements(rng.uniform(6.8e6, 7.2e6, n), rng.normal(0, 1e-3, n), rng.normal(0, 1e-3, n),
                           rng.uniform(0.5, 1.0, n), rng.uniform(0, 2 * np.pi, n), rng.uniform(0, 2 * np.pi, n))
    r, v = me.mean_to_osculating(mean)
    back, iters = me.osculating_to_mean(r, v, return_iterations=True)
    assert iters.max() < 10
    one = me.osculating_to_mean(r[17], v[17])
    assert one.a_m == pytest.approx(back.a_m[17], rel=1e-14)
    np.testing.assert_allclose(back.a_m, mean.a_m, rtol=1e-12)
    d = back.as_dict()
    assert set(d) == {"a_m", "e", "i_rad", "raan_rad", "argp_rad", "M_rad", "u_rad", "ex", "ey"}
    np.testing.assert_allclose(el.wrap_pi(d["argp_rad"] + d["M_rad"] - d["u_rad"]), 0.0, atol=1e-12)


def test_domain_errors():
    with pytest.raises(ValueError, match="critical"):
        me.mean_to_osculating(me.MeanElements(7e6, 1e-3, 0.0, np.arcsin(np.sqrt(0.8)), 0.0, 0.0))
    with pytest.raises(ValueError, match="equatorial"):
        me.mean_to_osculating(me.MeanElements(7e6, 1e-3, 0.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="non-finite"):
        me.osculating_to_mean(np.array([np.nan, 0, 0]), np.array([0, 7e3, 0]))
    # the array form (what the ground's estimator calls) checks the same things
    with pytest.raises(ValueError, match="non-finite"):
        me.osculating_to_mean_array(np.array([[np.nan, 0, 0]]), np.array([[0, 7e3, 0]]))
    with pytest.raises(ValueError, match="equatorial"):
        me.osculating_to_mean_array(np.array([[7e6, 0, 0]]), np.array([[0, 7.5e3, 0]]))


def test_array_form_is_the_mean_elements():
    """``osculating_to_mean_array`` holds the six mean elements of ``osculating_to_mean`` as columns."""
    rng = np.random.default_rng(5)
    n = 50
    mean = me.MeanElements(rng.uniform(6.8e6, 7.2e6, n), rng.normal(0, 1e-3, n), rng.normal(0, 1e-3, n),
                           rng.uniform(0.5, 1.0, n), rng.uniform(0, 2 * np.pi, n), rng.uniform(0, 2 * np.pi, n))
    r, v = me.mean_to_osculating(mean)
    arr, iters = me.osculating_to_mean_array(r, v)
    assert arr.shape == (n, 6) and iters.shape == (n,)
    back = me.osculating_to_mean(r, v)
    np.testing.assert_array_equal(arr, np.stack(back.as_tuple(), axis=-1))
    np.testing.assert_allclose(arr[:, 0], mean.a_m, rtol=1e-12)


def test_frozen_eccentricity_with_j3():
    """With J3 the e-vector circles the frozen point (0, eps2); eps2 ~ -J3 R sin i / (2 J2 a)."""
    rates = me.secular_rates(M0, me.EGM96_ZONALS)
    approx = -me.EGM96_ZONALS.j3 * me.EGM96_ZONALS.r_ref_m * np.sin(M0.i_rad) / (2 * me.EGM96_ZONALS.j2 * M0.a_m)
    assert rates["eps2"] == pytest.approx(approx, rel=0.1)
    # a frozen orbit stays frozen
    frozen = me.MeanElements(M0.a_m, 0.0, float(rates["eps2"]), M0.i_rad, 1.0, 0.3)
    later = me.propagate_mean(frozen, 30 * 86400.0, me.EGM96_ZONALS)
    # stays within eps1*eps2 (~4e-7) of the frozen point: the theory's ellipse is not a circle
    assert abs(later.ex) < 1e-6 and later.ey == pytest.approx(rates["eps2"], abs=1e-6)


def test_j2_to_j6_truth_needs_the_full_theory():
    """Truth with EGM96 zonals J2..J6 (DOP853): the J2..J6 theory keeps mean a constant to
    0.28 m and the e-vector on its predicted path to 8e-6; the J2-only theory does not
    (29.6 m, 9e-5: the J3/J5 frozen-eccentricity terms are missing)."""
    from ground_j2_truth import j2_acceleration, propagate_zonal, zonal_acceleration
    from interfaces.astro.constants import J_ZONALS_EGM96
    f = me.EGM96_ZONALS
    r_test = np.array([3e6, 4e6, 5e6])
    np.testing.assert_allclose(zonal_acceleration(r_test, f.mu_m3_s2, f.r_ref_m, {2: f.j2}),
                               j2_acceleration(r_test, f.mu_m3_s2, f.r_ref_m, f.j2), rtol=1e-14)
    r0, v0 = me.mean_to_osculating(M0, f)
    t = np.arange(0.0, 86400.0 + 1.0, 120.0)
    r, v = propagate_zonal(r0, v0, t, f.mu_m3_s2, f.r_ref_m, J_ZONALS_EGM96)
    figures = {}
    for name, field in (("full", f), ("j2", F)):
        mean = me.osculating_to_mean(r, v, field)
        first = me.MeanElements(*(x[0] for x in mean.as_tuple()))
        pred = me.propagate_mean(first, t, field)
        figures[name] = (np.ptp(mean.a_m), np.max(np.hypot(mean.ex - pred.ex, mean.ey - pred.ey)),
                         np.max(np.abs(el.wrap_pi(mean.raan_rad - pred.raan_rad))))
    assert figures["full"][0] <= 2.0 and figures["j2"][0] > 10.0
    assert figures["full"][1] < 2e-5 and figures["j2"][1] > 5e-5
    assert figures["full"][2] < 2e-5
