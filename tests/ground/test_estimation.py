"""Tests of ground.estimation: WLS mean elements from the noisy GNSS fixes of one contact.

Truth: a known mean orbit propagated by the theory itself and converted to osculating
states (so the true mean elements at the epoch are known exactly), plus white GNSS noise
of 5 m / 5 cm/s 1-sigma per axis, one fix per minute. Measured (180 fixes over 3 h):
1-sigma a 1.3 m, ex/ey 7.5e-7, i 4e-7 rad, raan 7e-7 rad, u 2e-6 rad; normalised errors
over 30 seeds have a standard deviation of 0.9-1.3 (the reported sigma is honest to ~30 %).
"""
import numpy as np
import pytest

from ground import estimation as es
from ground import mean_elements as me
from interfaces.astro import elements as el

TRUTH = me.MeanElements(6922.5e3, 0.0008, 0.0003, np.radians(35.008), 1.0, 0.3)


def _fixes(t, seed, a_dot=0.0, epoch=None):
    rng = np.random.default_rng(seed)
    dt = t - (t[-1] if epoch is None else epoch)
    m = me.propagate_mean(TRUTH, dt)
    if a_dot:
        rates = me.secular_rates(TRUTH)
        m = me.MeanElements(m.a_m + a_dot * dt, m.ex, m.ey, m.i_rad, m.raan_rad,
                            m.alpha_rad - 0.75 * rates["alpha_dot_rad_s"] / TRUTH.a_m * a_dot * dt ** 2)
    r, v = me.mean_to_osculating(m)
    return r + rng.normal(0.0, 5.0, r.shape), v + rng.normal(0.0, 0.05, v.shape)


def _normalised_error(est):
    d = np.array(est.mean.as_tuple()) - np.array(TRUTH.as_tuple())
    d[4:] = el.wrap_pi(d[4:])
    return d / np.array([est.sigma[k] for k in es.PARAMS])


def test_estimate_within_reported_uncertainty():
    t = np.arange(180) * 60.0
    r, v = _fixes(t, 1)
    est = es.estimate_mean_elements(t, r, v)
    assert est.epoch_t_s == t[-1] and est.n_fixes == 180
    assert np.all(np.abs(_normalised_error(est)) < 4.0)
    assert est.sigma["a_m"] < 5.0                 # m; single-fix mean a scatter is ~90 m
    assert est.sigma["alpha_rad"] * TRUTH.a_m < 50.0   # along-track, m
    assert est.residual_rms["a_m"] > 30.0         # the per-fix noise really was large


def test_uncertainty_is_calibrated_over_seeds():
    t = np.arange(180) * 60.0
    z = np.array([_normalised_error(es.estimate_mean_elements(t, *_fixes(t, 100 + s))) for s in range(30)])
    assert np.all(z.std(axis=0) < 1.7) and np.all(z.std(axis=0) > 0.5)
    assert np.all(np.abs(z.mean(axis=0)) < 1.0)


def test_uncertainty_shrinks_as_one_over_sqrt_n():
    """Same 3-hour arc, one fix per minute vs one every 4 minutes: sigma ratio ~ sqrt(4)."""
    t_dense = np.arange(0.0, 10800.0, 60.0)
    t_sparse = t_dense[::4]
    ratios = []
    for seed in range(5):
        dense = es.estimate_mean_elements(t_dense, *_fixes(t_dense, seed), epoch_t_s=10800.0)
        sparse = es.estimate_mean_elements(t_sparse, *_fixes(t_sparse, seed, epoch=10800.0), epoch_t_s=10800.0)
        ratios.append([sparse.sigma[k] / dense.sigma[k] for k in es.PARAMS])
    ratio = np.mean(ratios, axis=0)
    np.testing.assert_allclose(ratio, 2.0, rtol=0.3)


def test_given_epoch_and_a_dot_fit():
    t = np.arange(180) * 60.0
    r, v = _fixes(t, 3, a_dot=-3.5e-4, epoch=5000.0)
    est = es.estimate_mean_elements(t, r, v, epoch_t_s=5000.0, fit_a_dot=True)
    assert est.params[-1] == "a_dot_m_s"
    assert abs(est.a_dot_m_s + 3.5e-4) < 4 * est.sigma["a_dot_m_s"]
    assert abs(est.mean.a_m - TRUTH.a_m) < 4 * est.sigma["a_m"]
    # not fitting the 30 m/day decay costs well under the noise over 3 h
    est0 = es.estimate_mean_elements(t, r, v, epoch_t_s=5000.0)
    assert abs(est0.mean.a_m - TRUTH.a_m) < 4 * est0.sigma["a_m"]
    d = est0.to_dict()
    assert d["epoch_t_s"] == 5000.0 and "u_rad" in d and "a_m" in d["sigma"]


def test_bad_input():
    t = np.arange(2) * 60.0
    r, v = _fixes(t, 0)
    with pytest.raises(ValueError, match="at least"):
        es.estimate_mean_elements(t, r, v)
    t = np.zeros(10)
    r, v = _fixes(np.arange(10) * 60.0, 0)
    with pytest.raises(ValueError):
        es.estimate_mean_elements(t[:5], r, v)
    r[0, 0] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        es.estimate_mean_elements(np.arange(10) * 60.0, r, v)


def _with_outliers(t, seed, k, error_m):
    """The noisy fixes of ``_fixes`` with ``k`` of them moved by ``error_m`` (m) in random
    directions (the ``gnss_outliers`` fault's model); returns r, v and the outliers' indices."""
    r, v = _fixes(t, seed)
    rng = np.random.default_rng(1000 + seed)
    idx = np.sort(rng.choice(t.size, k, replace=False))
    d = rng.normal(size=(k, 3))
    r = r.copy()
    r[idx] += error_m[:, None] * d / np.linalg.norm(d, axis=1)[:, None]
    return r, v, idx


def test_no_outlier_gates_nothing_and_changes_no_bit():
    t = np.arange(180) * 60.0
    for seed in range(5):
        r, v = _fixes(t, 200 + seed)
        est = es.estimate_mean_elements(t, r, v)
        plain = es.estimate_mean_elements(t, r, v, gate=False)
        assert est.n_rejected == 0
        assert est.mean.as_tuple() == plain.mean.as_tuple()
        assert np.array_equal(est.covariance, plain.covariance)


def test_outliers_are_rejected_and_the_estimate_is_as_good_as_without():
    """2 % of the fixes off by 0.5-2 km: exactly those are rejected, the estimate is the fit of
    the clean fixes (bit for bit) and within 4 sigma of the truth; without the gate the
    outliers' scatter inflates every reported sigma (by 1.2-3.9 here)."""
    t = np.arange(180) * 60.0
    for seed in range(5):
        rng = np.random.default_rng(seed)
        r, v, idx = _with_outliers(t, 300 + seed, 4, rng.uniform(500.0, 2000.0, 4))
        est = es.estimate_mean_elements(t, r, v)
        assert est.n_rejected == 4 and est.n_fixes == 180
        clean = np.setdiff1d(np.arange(t.size), idx)
        ref = es.estimate_mean_elements(t[clean], r[clean], v[clean], epoch_t_s=t[-1])
        assert est.mean.as_tuple() == ref.mean.as_tuple()
        assert np.all(np.abs(_normalised_error(est)) < 4.0)
        plain = es.estimate_mean_elements(t, r, v, gate=False)
        assert all(plain.sigma[k] > 1.15 * est.sigma[k] for k in es.PARAMS)


def test_a_firing_in_the_arc_is_not_an_outlier():
    """A 900 s firing of 1.5 mm/s^2 along-track in the middle of the arc (the chaser's): a
    smooth change, not rejected (the fit is poor, the flight software does not use it)."""
    t = np.arange(180) * 60.0
    r, v = _fixes(t, 7)
    along = v / np.linalg.norm(v, axis=1)[:, None]
    tb = np.clip(t - 5400.0, 0.0, 900.0)
    shift = 0.5 * 1.5e-3 * tb ** 2 + 1.5e-3 * 900.0 * np.clip(t - 6300.0, 0.0, None)
    est = es.estimate_mean_elements(t, r + shift[:, None] * along, v)
    assert est.n_rejected == 0


def test_gate_never_takes_a_large_part_of_the_arc():
    """A quarter of the fixes off by 1 km is not a few outliers: the plain fit is kept."""
    t = np.arange(180) * 60.0
    r, v = _fixes(t, 8)
    r = r.copy()
    r[::4] += np.array([1000.0, 0.0, 0.0])
    est = es.estimate_mean_elements(t, r, v)
    assert est.n_rejected == 0
    assert est.mean.as_tuple() == es.estimate_mean_elements(t, r, v, gate=False).mean.as_tuple()


def test_gate_scale_and_local_innovation():
    """Isotropic Gaussian innovations: the gate's sigma is the per-axis sigma (chi_3 median);
    a quadratic trend of any size leaves only the noise in the local innovation."""
    rng = np.random.default_rng(5)
    d = np.linalg.norm(rng.normal(0.0, 7.0, (200_000, 3)), axis=1)
    keep = es.gate_outliers(d, np.ones(d.size, bool), k=3.0)
    # P(chi_3 > 3) = erfc(3/sqrt 2) + sqrt(2/pi) 3 exp(-4.5) = 0.02929
    assert 1 - keep.mean() == pytest.approx(0.02929, rel=0.05)
    t = np.arange(100) * 60.0
    trend = np.stack([1e-3 * t ** 2, -0.5 * t, 300.0 + 0 * t], axis=1)
    innov = es.local_innovation_m(t, trend, np.ones(t.size, bool))
    assert np.max(innov) < 1e-6 * np.max(np.abs(trend))


@pytest.mark.parametrize("fit_a_dot", [False, True])
def test_analytic_jacobian_matches_central_differences(fit_a_dot):
    """The fit's Jacobian (analytic in the linear parameters, chain rule through the theory's
    rates for a and i) against fourth-order central differences of the model itself over a
    3-hour arc, steps chosen per parameter (mm-level in a, 1e-8 rad)."""
    x = np.array(TRUTH.as_tuple() + ((-3.5e-4,) if fit_a_dot else ()))
    dt = np.arange(-180, 1) * 60.0
    field = np.array(me.EGM96_ZONALS.args())
    jac = np.empty((6, dt.size, x.size))
    es._jacobian_k(x, dt, field, jac)

    def model(xx):
        out = np.empty((dt.size, 6))
        es._model_k(xx, dt, field, out)
        return out

    steps = np.array([5.0, 1e-6, 1e-6, 1e-5, 1e-5, 1e-5, 1e-6])[:x.size]
    for j, h in enumerate(steps):
        e = np.zeros(x.size)
        e[j] = h
        fd = (8 * (model(x + e) - model(x - e)) - (model(x + 2 * e) - model(x - 2 * e))) / (12 * h)
        scale = np.max(np.abs(fd), axis=0)
        err = np.max(np.abs(jac[:, :, j].T - fd), axis=0)
        assert np.all(err <= 1e-6 * scale + 1e-14), (j, err, scale)


def test_small_linear_algebra_matches_numpy():
    """The fit's hand-written 6x6/7x7 kernels against numpy's LAPACK: Cholesky factor and
    solve, and the 2-norm condition number (Jacobi eigenvalues) of ill-conditioned symmetric
    positive definite matrices up to 1e11."""
    rng = np.random.default_rng(11)
    for p in (6, 7):
        for log_cond in (0.0, 4.0, 8.0, 11.0):
            q, _ = np.linalg.qr(rng.normal(size=(p, p)))
            a = (q * np.logspace(0.0, -log_cond, p)) @ q.T
            a = 0.5 * (a + a.T)
            low, ok = es._cholesky_k(a)
            assert ok
            np.testing.assert_allclose(low, np.linalg.cholesky(a), rtol=1e-6, atol=1e-12 * np.abs(low).max())
            b = rng.normal(size=p)
            np.testing.assert_allclose(a @ es._cho_solve_k(low, b), b, rtol=0, atol=1e-14 * 10 ** log_cond * np.abs(b).max())
            assert es._sym_cond_k(a) == pytest.approx(np.linalg.cond(a), rel=1e-4)
    assert not es._cholesky_k(np.diag([1.0, -1.0, 1.0, 1.0, 1.0, 1.0]))[1]
