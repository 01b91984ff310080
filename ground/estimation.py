"""Mean elements at an epoch from the GNSS fixes of one contact, by weighted least squares.

Method
------
1. Each fix (t_k, r_k, v_k) (GCRF, SI) is converted to Eckstein-Hechler mean elements
   ``y_k = (a, ex, ey, i, raan, alpha)`` (``ground.mean_elements``). A single fix's mean
   elements carry the GNSS noise amplified by the conversion (5 cm/s of velocity noise is
   ~2 dv / n ~ 90 m of semi-major axis), so one fix is not an estimate.
2. The model maps the epoch parameters ``x = (a, ex, ey, i, raan, alpha)[, a_dot]`` to
   each fix time with the theory's secular drift (``propagate_mean``: node and argument
   of latitude drift linearly, the eccentricity vector turns about the frozen point). With
   ``fit_a_dot`` the semi-major axis drifts linearly, ``a(t) = a + a_dot dt``, and the
   argument of latitude gets the matching quadratic term ``0.5 (d alpha_dot / d a) a_dot dt^2``.
3. Gauss-Newton on all fixes with a 6x6 weight ``W = S^-1``, where ``S`` is the covariance
   of the per-fix mean-element residuals estimated from the residuals themselves (full
   matrix when there are at least 20 fixes, diagonal otherwise), iterated to convergence.
   The estimate's covariance is ``(sum_k J_k^T W J_k)^-1``; it scales as 1/N.

Implementation: the fit is one compiled call per contact (``_fit_k``, numba): the model
(the theory's rates depend on a and i only, so one cos/sin per fix), its analytic Jacobian
(``_jacobian_k``: linear in ex, ey, raan, alpha, a_dot; a and i also through the rates,
whose derivatives are central differences of the coefficients), the weight applied as
whitening by the Cholesky factor of ``S`` and the normal matrix as ``B^T B``. A contact of
~175 fixes costs ~0.5 ms in all (conversion to mean elements, fit, gate), against ~4.7 ms
for the numpy version before (issue 12).

Choice on drag (``fit_a_dot``): off by default. At 547 km the decay is ~30 m/day, i.e.
~4 m over a 3-hour contact arc, below the ~5-10 m 1-sigma of the fitted a from ~180 fixes,
and an extra parameter correlated with a and alpha inflates their uncertainty. The
along-track effect it leaves (an alpha bias ~ a_dot T^2 n / (4 a), ~1e-6 rad or ~6 m at
the arc end) is within the noise. Turn it on for arcs of many hours or high drag.

Outliers (GNSS fixes off by hundreds of metres or more, the ``gnss_outliers`` fault) are
gated after the fit (``gate_outliers``) in position: the fitted mean elements give the
osculating position at each fix time (``position_residuals``) and the residual vectors
``D_k = r_k - r_model(t_k)``. Those hold the theory's own error (tens to hundreds of
metres, smooth, largest at the arc ends: a plain k-sigma test on ``|D_k|`` rejects good
fixes there), so each ``D_k`` is compared with a quadratic in time fitted to its
``2 GATE_HALF_WINDOW`` nearest kept neighbours, itself left out (``local_innovation_m``):
what is left is the receiver noise (measured on the 101-day mission: robust sigma 5.6-6.4 m
for 5 m per axis, largest ratio to it of a good fix 10.1, at a firing's onset; outliers of
0.5-2 km at 78 or more). A fix whose innovation exceeds ``GATE_K`` = 20 robust sigmas
(``median / 1.538``, the median length of an isotropic 3-D Gaussian vector) and the largest
in its window is rejected; the others are judged again without it (``gate_arc``, at most
``GATE_ROUNDS`` rounds), then the kept fixes are fitted again, once. With no outlier nothing
is refitted: the estimate is bit for bit the plain fit, for ~0.1 ms more per estimate. Not more than ``GATE_MAX_FRACTION`` of the
fixes is ever rejected: more is not a few outliers, and the plain fit is kept.

The residuals' own short-periodic content (the theory's ~1e-5 error in e) is absorbed in
``S``; the covariance is therefore an honest scatter-based figure, not the GNSS noise
model.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ground import mean_elements as me
from interfaces.astro import elements as _el

PARAMS = ("a_m", "ex", "ey", "i_rad", "raan_rad", "alpha_rad")
PARAMS_WITH_A_DOT = PARAMS + ("a_dot_m_s",)
_STEP_TOL = np.array([1e-3, 1e-10, 1e-10, 1e-10, 1e-10, 1e-9, 1e-8])  # 1 mm; 1e-9 rad of u = 7 mm

#: Fixes whose local position innovation exceeds this many robust sigmas are rejected.
GATE_K = 20.0
#: Neighbours on each side of a fix that its local quadratic is fitted to.
GATE_HALF_WINDOW = 5
#: At most this many rounds of the gate (one refit at the end).
GATE_ROUNDS = 10
#: Never reject more than this fraction of the fixes (more is not outliers: keep the plain fit).
GATE_MAX_FRACTION = 0.2
#: Median of |x| for an isotropic 3-D Gaussian x of unit sigma per axis (chi_3 median).
_CHI3_MEDIAN = 1.5382
#: Robust sigma floor (m): a noise-free arc gates nothing.
_SIGMA_FLOOR_M = 0.01

__all__ = ["MeanEstimate", "estimate_mean_elements", "PARAMS", "PARAMS_WITH_A_DOT"]


@dataclass(frozen=True, slots=True)
class MeanEstimate:
    """Mean elements at ``epoch_t_s`` with their 1-sigma uncertainty.

    ``covariance`` is in the order of ``params`` (SI, rad); ``sigma`` maps each
    parameter name to its 1-sigma; ``residual_rms`` maps the six mean elements to the
    RMS of the post-fit residuals; ``a_dot_m_s`` is 0.0 when it was not fitted.
    """

    epoch_t_s: float
    mean: me.MeanElements
    a_dot_m_s: float
    params: tuple
    covariance: np.ndarray
    sigma: dict
    residual_rms: dict
    n_fixes: int
    iterations: int
    #: fixes rejected by the outlier gate (``n_fixes`` counts every fix of the arc)
    n_rejected: int = 0

    def to_dict(self) -> dict:
        """Plain-float dictionary (for messages and uplink payloads)."""
        d = self.mean.as_dict()
        out = {"epoch_t_s": float(self.epoch_t_s), "n_fixes": int(self.n_fixes)}
        out.update({k: float(v) for k, v in d.items()})
        out["a_dot_m_s"] = float(self.a_dot_m_s)
        out["sigma"] = {k: float(v) for k, v in self.sigma.items()}
        return out




def local_innovation_m(t_s: np.ndarray, d_m: np.ndarray, keep: np.ndarray,
                       half: int = GATE_HALF_WINDOW) -> np.ndarray:
    """Length (m) of each residual vector ``d_m`` (N, 3) minus a quadratic in time fitted to
    the kept (``keep``, bool N) of its ``2 half`` nearest neighbours, itself excluded (the
    window of ``2 half + 1`` fixes is shifted inside the arc at its ends). ``t_s`` ascending.
    Neighbours farther than ``half + 1`` median fix intervals (across a gap) are not used; a
    fix with fewer than 4 usable neighbours gets 0 (it cannot be judged). Compiled
    (``_local_innovation_k``)."""
    t = np.ascontiguousarray(t_s, dtype=float)
    return _local_innovation_k(t, np.ascontiguousarray(d_m, dtype=float), np.ascontiguousarray(keep, dtype=np.bool_),
                               int(half), float(np.median(np.diff(t))) / 60.0)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _local_innovation_k(t, d, keep, half, step_min):
    """``local_innovation_m`` with the median fix interval ``step_min`` (min) given."""
    n = t.shape[0]
    w = min(2 * half + 1, n)
    out = np.zeros(n)
    reach = (half + 1) * step_min
    for k in range(n):
        start = min(max(k - half, 0), n - w)
        # least squares c0 + c1 tau + c2 tau^2 on the used neighbours: c0 by Cramer's rule from
        # the moments S_j = sum tau^j and T_j = sum tau^j d (per axis)
        s0 = s1 = s2 = s3 = s4 = 0.0
        t0 = np.zeros(3)
        t1 = np.zeros(3)
        t2 = np.zeros(3)
        used = 0
        for j in range(start, start + w):
            tau = (t[j] - t[k]) / 60.0          # min, 0 at the fix
            if j == k or not keep[j] or not abs(tau) <= reach:
                continue
            used += 1
            tau2 = tau * tau
            s0 += 1.0
            s1 += tau
            s2 += tau2
            s3 += tau2 * tau
            s4 += tau2 * tau2
            for c in range(3):
                t0[c] += d[j, c]
                t1[c] += tau * d[j, c]
                t2[c] += tau2 * d[j, c]
        m00 = s2 * s4 - s3 * s3
        det = s0 * m00 - s1 * (s1 * s4 - s2 * s3) + s2 * (s1 * s3 - s2 * s2)
        if used >= 4 and det > 1e-9 * max(s0 * m00, 1e-300):
            q = 0.0
            for c in range(3):
                c0 = (t0[c] * m00 - s1 * (t1[c] * s4 - s3 * t2[c]) + s2 * (t1[c] * s3 - s2 * t2[c])) / det
                q += (d[k, c] - c0) ** 2
            out[k] = math.sqrt(q)
    return out


def gate_outliers(innovation_m: np.ndarray, keep: np.ndarray, k: float = GATE_K) -> np.ndarray:
    """Fixes whose innovation is within ``k`` robust sigmas, ``sigma = max(median of the kept
    fixes' innovations / 1.538, 1 cm)`` (bool, N)."""
    return innovation_m <= k * _robust_sigma(innovation_m, keep)


def _robust_sigma(innovation_m: np.ndarray, keep: np.ndarray) -> float:
    return max(float(np.median(innovation_m[keep])) / _CHI3_MEDIAN, _SIGMA_FLOOR_M) if keep.any() else _SIGMA_FLOOR_M


def position_residuals(est: "MeanEstimate", t_s: np.ndarray, r_gcrf_m: np.ndarray, field) -> np.ndarray:
    """Fix minus the osculating position of the fitted mean elements, (N, 3) (m, GCRF):
    the mean elements propagated to each fix (``_model``), the theory's short-periodic terms
    (``ground.mean_elements``), Kepler's equation and the two-body position. Compiled
    (``_position_residuals_k``)."""
    x = np.array(est.mean.as_tuple() + ((est.a_dot_m_s,) if len(est.params) > 6 else ()))
    dt = np.ascontiguousarray(np.asarray(t_s, dtype=float) - est.epoch_t_s)
    f = np.array(field.args())
    m = np.empty((dt.shape[0], 6))
    _model_k(x, dt, f, m)
    code = me._domain_check_k(m, np.zeros(dt.shape[0], dtype=np.int64), field.r_ref_m, 1)
    if 0 <= code < 4:
        raise ValueError(me._DOMAIN_ERRORS[code])
    return _position_residuals_k(m, np.ascontiguousarray(r_gcrf_m, dtype=float), f)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _position_residuals_k(mean, r, field):
    """r minus the osculating position of the mean elements ``mean`` (N, 6): the theory's
    short-periodic terms, then the two-body position."""
    n = mean.shape[0]
    out = np.empty((n, 3))
    for k in range(n):
        a, ex, ey, i, raan, alpha = me._short_periodic(mean[k, 0], mean[k, 1], mean[k, 2], mean[k, 3], mean[k, 4],
                                                       mean[k, 5], field[0], field[1], field[2], field[3], field[4],
                                                       field[5], field[6])
        e = math.sqrt(ex * ex + ey * ey)
        argp = math.atan2(ey, ex) if e > 0.0 else 0.0
        m_anom = alpha - argp
        mw = _norm_angle(m_anom)
        ecc = mw + e * math.sin(mw)
        for _ in range(30):      # Newton on Kepler's equation M = E - e sin E
            dd = (ecc - e * math.sin(ecc) - mw) / (1.0 - e * math.cos(ecc))
            ecc -= dd
            if abs(dd) < 1e-15:
                break
        beta = e / (1.0 + math.sqrt(1.0 - e * e))
        nu = ecc + 2.0 * math.atan2(beta * math.sin(ecc), 1.0 - beta * math.cos(ecc)) + (m_anom - mw)
        p = a * (1.0 - e * e)
        rr = p / (1.0 + e * math.cos(nu))
        u = argp + nu
        cu, su = math.cos(u), math.sin(u)
        co, so = math.cos(raan), math.sin(raan)
        ci, si = math.cos(i), math.sin(i)
        out[k, 0] = r[k, 0] - rr * (co * cu - so * su * ci)
        out[k, 1] = r[k, 1] - rr * (so * cu + co * su * ci)
        out[k, 2] = r[k, 2] - rr * (su * si)
    return out


def estimate_mean_elements(t_s, r_gcrf_m, v_gcrf_m_s, epoch_t_s: float | None = None,
                           field: me.ZonalField = me.EGM96_ZONALS, fit_a_dot: bool = False,
                           max_iter: int = 20, gate: bool = True) -> MeanEstimate:
    """Weighted least-squares mean elements at an epoch from the fixes of one contact,
    outliers gated (``gate_outliers``, see the module docstring; ``gate=False``: none).

    Parameters
    ----------
    t_s : array_like, shape (N,)
        Fix times (s, from the scenario epoch).
    r_gcrf_m, v_gcrf_m_s : array_like, shape (N, 3)
        GNSS positions (m) and velocities (m/s), GCRF.
    epoch_t_s : float, optional
        Reference epoch (s); default the last fix time.
    field : ZonalField
        Gravity field of the mean-element theory.
    fit_a_dot : bool
        Also fit a linear semi-major-axis drift (drag), see the module docstring.
    max_iter : int
        Gauss-Newton iteration cap.

    Returns
    -------
    MeanEstimate

    Raises
    ------
    ValueError
        Fewer fixes than needed (3, or 4 with ``fit_a_dot``), mismatched shapes,
        non-finite values, or a singular normal matrix (e.g. all fixes at one time).
    """
    t = np.asarray(t_s, dtype=float).reshape(-1)
    r = np.asarray(r_gcrf_m, dtype=float).reshape(-1, 3)
    v = np.asarray(v_gcrf_m_s, dtype=float).reshape(-1, 3)
    n = t.shape[0]
    if r.shape[0] != n or v.shape[0] != n:
        raise ValueError("t_s, r_gcrf_m and v_gcrf_m_s must have the same number of fixes")
    if n < (4 if fit_a_dot else 3):
        raise ValueError(f"need at least {4 if fit_a_dot else 3} fixes, got {n}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(r)) and np.all(np.isfinite(v))):
        raise ValueError("non-finite fix")
    epoch = float(t.max() if epoch_t_s is None else epoch_t_s)
    dt = t - epoch

    y, _ = me.osculating_to_mean_array(r, v, field)
    est = _fit(y, dt, epoch, field, fit_a_dot, max_iter, n)
    if not gate:
        return est
    if n < 2 * GATE_HALF_WINDOW + 1:
        return est
    keep = gate_arc(t, position_residuals(est, t, r, field))
    n_keep = int(np.count_nonzero(keep))
    if n_keep == n or n - n_keep > GATE_MAX_FRACTION * n:
        return est          # nothing to reject, or not a few outliers: the plain fit
    return _fit(y[keep], dt[keep], epoch, field, fit_a_dot, max_iter, n)


def gate_arc(t_s: np.ndarray, d_m: np.ndarray, k: float = GATE_K, rounds: int = GATE_ROUNDS) -> np.ndarray:
    """The fixes of an arc that are not outliers (bool, N), from their position residuals
    ``d_m`` (N, 3, m) at times ``t_s``.

    Each round judges every fix against its kept neighbours (``local_innovation_m``,
    ``gate_outliers``): a fix beyond the gate is rejected only if its innovation is the
    largest in its window (an outlier also disturbs its neighbours' predictions, less than
    its own), a rejected fix within the gate is taken back; until nothing changes.
    """
    n = t_s.size
    order = np.argsort(t_s, kind="stable")
    ts = np.ascontiguousarray(t_s[order], dtype=float)
    ds = np.ascontiguousarray(d_m[order], dtype=float)
    step_min = float(np.median(np.diff(ts))) / 60.0
    keep = np.ones(n, dtype=bool)
    for _ in range(rounds):
        innov = _local_innovation_k(ts, ds, keep, GATE_HALF_WINDOW, step_min)
        keep, go_on = _gate_round_k(innov, keep, k * _robust_sigma(innov, keep), GATE_HALF_WINDOW)
        if not go_on:
            break
    out = np.empty(n, dtype=bool)
    out[order] = keep
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _gate_round_k(innov, keep, limit, half):
    """One round of ``gate_arc``: (the new kept set, whether it changed). A fix beyond
    ``limit`` is rejected if it is the largest of its window's kept innovations; a rejected
    fix within it is taken back. (The medians stay in numpy: compiling them costs seconds.)"""
    n = innov.shape[0]
    w = min(2 * half + 1, n)
    any_bad = False
    for j in range(n):
        if not innov[j] <= limit:
            any_bad = True
    all_kept = True
    for j in range(n):
        all_kept = all_kept and keep[j]
    if not any_bad and all_kept:
        return keep, False
    new = np.empty(n, dtype=np.bool_)
    changed = False
    for j in range(n):
        bad = not innov[j] <= limit
        start = min(max(j - half, 0), n - w)
        top = 0.0
        for m in range(start, start + w):
            v = innov[m] if keep[m] else 0.0
            if v > top or m == start:
                top = v
        worst = innov[j] >= top
        new[j] = (not (bad and worst)) if keep[j] else (not bad)
        changed = changed or new[j] != keep[j]
    return new, changed


def _fit(y: np.ndarray, dt: np.ndarray, epoch: float, field, fit_a_dot: bool, max_iter: int,
         n_arc: int) -> MeanEstimate:
    """The weighted least-squares fit of mean elements ``y`` (N, 6) at offsets ``dt`` (s);
    ``n_arc``: the fixes of the whole arc (``n_fixes``), the rest were rejected.

    Initial guess: each fix mapped to the epoch by the secular drift, averaged. Three passes
    of Gauss-Newton, each with the weight ``W = S^-1`` of the previous pass's residual
    covariance (first pass: a rough per-element scale) and a chord method (the model is
    close to linear in x over a few hours: the first iteration's Jacobian serves the pass);
    the covariance uses a fresh Jacobian at the solution. Compiled (``_fit_k``; like the
    other kernels the ground calls per contact, without the GIL: in the in-process run the
    truth's worker thread runs its Python meanwhile)."""
    n = y.shape[0]
    x, cov, rms, iterations, ok = _fit_k(np.ascontiguousarray(y, dtype=float), np.ascontiguousarray(dt, dtype=float),
                                         np.array(field.args()), bool(fit_a_dot), int(max_iter), _STEP_TOL)
    if not ok:
        raise ValueError("singular normal matrix: the fixes do not determine the elements")
    names = PARAMS_WITH_A_DOT if fit_a_dot else PARAMS
    sig = np.sqrt(np.diag(cov))
    x[4] = _el.wrap_2pi(x[4])
    x[5] = _el.wrap_2pi(x[5])
    mean = me.MeanElements(float(x[0]), float(x[1]), float(x[2]), float(x[3]), float(x[4]), float(x[5]))
    return MeanEstimate(
        epoch_t_s=epoch, mean=mean, a_dot_m_s=float(x[6]) if fit_a_dot else 0.0, params=names,
        covariance=cov, sigma=dict(zip(names, sig.tolist())),
        residual_rms=dict(zip(PARAMS, rms.tolist())),
        n_fixes=n_arc, iterations=iterations, n_rejected=n_arc - n)


# ------------------------------------------------------------------ compiled fit
# The Gauss-Newton fit below in one compiled call: per contact the numpy version spent
# ~4 ms in some 500 small-array calls (the model of ~180 fixes is a few microseconds of
# arithmetic). Same algorithm, same steps, same stopping rule; sums in a plain loop order.

_norm_angle = numba.njit(cache=True, error_model="numpy")(_el.wrap_pi_one)


@numba.njit(cache=True, error_model="numpy")
def _rates_k(x, field):
    """The theory's rates for the parameters ``x``: (n0 * apsidal, eps1, eps2, n0 * raan rate,
    n0 * alpha rate, d alpha_dot / d a) (rad/s, -, -, rad/s, rad/s, rad/s/m); they depend on a, i only."""
    (n0, apsidal, eps1, eps2, raan_rate, alpha_rate, _rdl, _g2, _g3, _g4, _g5, _g6, _si, _ci, _s2, _s4, _s6,
     _rdpom) = me._coefficients(x[0], x[3], field[0], field[1], field[2], field[3], field[4], field[5], field[6])
    return n0 * apsidal, eps1, eps2, raan_rate * n0, alpha_rate * n0, -1.5 * (alpha_rate * n0) / x[0]


@numba.njit(cache=True, error_model="numpy")
def _turn_k(rates, dt, cx, sx):
    """cos and sin of the eccentricity vector's turn at each offset (into ``cx``, ``sx``)."""
    for k in range(dt.shape[0]):
        ang = rates[0] * dt[k]
        cx[k] = math.cos(ang)
        sx[k] = math.sin(ang)


@numba.njit(cache=True, error_model="numpy")
def _eval_k(x, dt, rates, cx, sx, out):
    """``_model`` for one parameter vector ``x`` (6 or 7) into ``out`` (N, 6), from its rates
    (``_rates_k``) and turn (``_turn_k``): a and i constant (a + a_dot dt), raan and alpha
    linear (alpha with the a_dot quadratic), the e-vector on its ellipse about (0, eps2)."""
    _na, eps1, eps2, rn, an, dalpha_da = rates
    a_dot = x[6] if x.shape[0] > 6 else 0.0
    for k in range(dt.shape[0]):
        t = dt[k]
        out[k, 0] = x[0] + a_dot * t
        out[k, 1] = cx[k] * x[1] + sx[k] * (eps2 - (1.0 - eps1) * x[2])
        out[k, 2] = sx[k] * (1.0 + eps1) * x[1] + cx[k] * (x[2] - eps2) + eps2
        out[k, 3] = x[3]
        out[k, 4] = x[4] + rn * t
        out[k, 5] = x[5] + an * t + 0.5 * dalpha_da * a_dot * t * t


@numba.njit(cache=True, error_model="numpy")
def _model_k(x, dt, field, out):
    """``_model`` for one parameter vector ``x`` (6 or 7) into ``out`` (N, 6)."""
    rates = _rates_k(x, field)
    cx = np.empty(dt.shape[0])
    sx = np.empty(dt.shape[0])
    _turn_k(rates, dt, cx, sx)
    _eval_k(x, dt, rates, cx, sx, out)


@numba.njit(cache=True, error_model="numpy")
def _residuals_k(y, x, dt, field, out):
    _model_k(x, dt, field, out)
    for k in range(y.shape[0]):
        for c in range(6):
            r = y[k, c] - out[k, c]
            out[k, c] = _norm_angle(r) if c >= 3 else r


@numba.njit(cache=True, error_model="numpy")
def _jacobian_k(x, dt, field, jac):
    """d model / d x into ``jac`` (6, N, p) (element, fix, parameter), analytic: the model (``_eval_k``) is linear in ex,
    ey, raan, alpha and a_dot for given rates; a and i enter also through the rates, whose
    derivatives are central differences of the theory's coefficients (steps 1e-6 relative in
    a, 1e-6 rad in i: truncation ~1e-12, rounding ~1e-10 relative)."""
    p = x.shape[0]
    n = dt.shape[0]
    na, eps1, eps2, rn, an, dal = _rates_k(x, field)
    a_dot = x[6] if p > 6 else 0.0
    ex = x[1]
    ey = x[2]
    # d rates / d a (row 0) and d i (row 1): (na, eps1, eps2, rn, an, dalpha_da)
    dr = np.empty((2, 6))
    for row, j, h in ((0, 0, 1e-6 * x[0]), (1, 3, 1e-6)):
        xp = x.copy()
        xm = x.copy()
        xp[j] += h
        xm[j] -= h
        rp = _rates_k(xp, field)
        rm = _rates_k(xm, field)
        for q in range(6):
            dr[row, q] = (rp[q] - rm[q]) / (2.0 * h)
    jac.fill(0.0)
    for k in range(n):
        t = dt[k]
        ang = na * t
        cx = math.cos(ang)
        sx = math.sin(ang)
        for row, j in ((0, 0), (1, 3)):
            dna, deps1, deps2, drn, dan, ddal = dr[row, 0], dr[row, 1], dr[row, 2], dr[row, 3], dr[row, 4], dr[row, 5]
            dcx = -sx * t * dna
            dsx = cx * t * dna
            jac[1, k, j] = dcx * ex + dsx * (eps2 - (1.0 - eps1) * ey) + sx * (deps2 + deps1 * ey)
            jac[2, k, j] = dsx * (1.0 + eps1) * ex + sx * deps1 * ex + dcx * (ey - eps2) - cx * deps2 + deps2
            jac[4, k, j] = drn * t
            jac[5, k, j] = dan * t + 0.5 * ddal * a_dot * t * t
        jac[0, k, 0] = 1.0
        jac[3, k, 3] = 1.0
        jac[1, k, 1] = cx
        jac[2, k, 1] = sx * (1.0 + eps1)
        jac[1, k, 2] = -sx * (1.0 - eps1)
        jac[2, k, 2] = cx
        jac[4, k, 4] = 1.0
        jac[5, k, 5] = 1.0
        if p > 6:
            jac[0, k, 6] = t
            jac[5, k, 6] = 0.5 * dal * t * t


# Small dense linear algebra by hand: numba's np.linalg compiles for seconds (the ground's
# first run after a change paid ~9 s more); these are a few 6x6 / 7x7 loops.

@numba.njit(cache=True, error_model="numpy")
def _cholesky_k(a):
    """Lower Cholesky factor of the symmetric positive definite ``a`` (p, p); (L, ok)."""
    p = a.shape[0]
    low = np.zeros((p, p))
    for i in range(p):
        for j in range(i + 1):
            s = a[i, j]
            for m in range(j):
                s -= low[i, m] * low[j, m]
            if i == j:
                if not s > 0.0:
                    return low, False
                low[i, i] = math.sqrt(s)
            else:
                low[i, j] = s / low[j, j]
    return low, True


@numba.njit(cache=True, error_model="numpy")
def _cho_solve_k(low, b):
    """x with ``L L^T x = b``."""
    p = low.shape[0]
    z = np.empty(p)
    for i in range(p):
        s = b[i]
        for m in range(i):
            s -= low[i, m] * z[m]
        z[i] = s / low[i, i]
    x = np.empty(p)
    for i in range(p - 1, -1, -1):
        s = z[i]
        for m in range(i + 1, p):
            s -= low[m, i] * x[m]
        x[i] = s / low[i, i]
    return x


@numba.njit(cache=True, error_model="numpy")
def _whiten_rows_k(c_low, v, n, width):
    """``C^-1 v`` per fix, in place: ``v`` (6, n, width) with ``S = C C^T`` the residual
    covariance (so the weight is ``W = S^-1 = C^-T C^-1``)."""
    for k in range(n):
        for q in range(width):
            for i in range(6):
                s = v[i, k, q]
                for m in range(i):
                    s -= c_low[i, m] * v[m, k, q]
                v[i, k, q] = s / c_low[i, i]


@numba.njit(cache=True, error_model="numpy")
def _normal_k(bw):
    """``B^T B`` (p, p) of the whitened Jacobian ``bw`` (6, N, p): ``sum_k J_k^T W J_k``
    (one BLAS product: five times faster than the loop, ~0.5 s to compile)."""
    six, n, p = bw.shape
    b2 = bw.reshape(six * n, p)
    return np.dot(b2.T, b2)


@numba.njit(cache=True, error_model="numpy")
def _rhs_k(bw, c_low, res):
    """``sum_k J_k^T W res_k`` (p,) from the whitened Jacobian and ``res`` (N, 6)."""
    six, n, p = bw.shape
    rw = np.empty((6, n, 1))
    for k in range(n):
        for c in range(6):
            rw[c, k, 0] = res[k, c]
    _whiten_rows_k(c_low, rw, n, 1)
    rhs = np.zeros(p)
    for c in range(six):
        for k in range(n):
            v = rw[c, k, 0]
            for a in range(p):
                rhs[a] += bw[c, k, a] * v
    return rhs


@numba.njit(cache=True, error_model="numpy")
def _sym_cond_k(a):
    """2-norm condition number of the symmetric ``a`` (p, p): ratio of its largest to its
    smallest eigenvalue magnitude, eigenvalues by cyclic Jacobi rotations."""
    p = a.shape[0]
    m = a.copy()
    for _sweep in range(100):
        off = 0.0
        diag = 0.0
        for i in range(p):
            diag += m[i, i] * m[i, i]
            for j in range(i + 1, p):
                off += m[i, j] * m[i, j]
        if off <= 1e-30 * diag:
            break
        for i in range(p):
            for j in range(i + 1, p):
                if m[i, j] == 0.0:
                    continue
                theta = (m[j, j] - m[i, i]) / (2.0 * m[i, j])
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                cs = 1.0 / math.sqrt(t * t + 1.0)
                sn = t * cs
                for k in range(p):       # columns i, j
                    mki = m[k, i]
                    mkj = m[k, j]
                    m[k, i] = cs * mki - sn * mkj
                    m[k, j] = sn * mki + cs * mkj
                for k in range(p):       # rows i, j
                    mik = m[i, k]
                    mjk = m[j, k]
                    m[i, k] = cs * mik - sn * mjk
                    m[j, k] = sn * mik + cs * mjk
    lo = np.inf
    hi = 0.0
    for i in range(p):
        v = abs(m[i, i])
        lo = min(lo, v)
        hi = max(hi, v)
    return hi / lo if lo > 0.0 else np.inf


@numba.njit(cache=True, error_model="numpy")
def _scaled_k(normal):
    """(scaled normal, scale d, ok): the equilibration and conditioning check of ``_ScaledSolver``."""
    p = normal.shape[0]
    d = np.empty(p)
    ok = True
    for a in range(p):
        d[a] = math.sqrt(normal[a, a]) if normal[a, a] >= 0.0 else np.nan
        if not (d[a] > 0.0) or not np.isfinite(d[a]):
            ok = False
    scaled = np.zeros((p, p))
    if ok:
        for a in range(p):
            for q in range(p):
                scaled[a, q] = normal[a, q] / (d[a] * d[q])
                ok = ok and np.isfinite(scaled[a, q])
        ok = ok and _sym_cond_k(scaled) <= 1e12
    return scaled, d, ok


@numba.njit(cache=True, error_model="numpy")
def _initial_guess_k(y, dt, field):
    """Each fix's mean elements mapped to the epoch with the secular drift (its own rates), then
    averaged (the angles as the direction of their mean unit vector)."""
    n = y.shape[0]
    acc = np.zeros(6)
    sn = np.zeros(3)
    cs = np.zeros(3)
    for k in range(n):
        yk = y[k]
        na, eps1, eps2, rn, an, _dalpha_da = _rates_k(yk, field)
        t = -dt[k]
        ang = na * t
        cx = math.cos(ang)
        sx = math.sin(ang)
        acc[0] += yk[0]
        acc[1] += cx * yk[1] + sx * (eps2 - (1.0 - eps1) * yk[2])
        acc[2] += sx * (1.0 + eps1) * yk[1] + cx * (yk[2] - eps2) + eps2
        sn[0] += math.sin(yk[3])
        cs[0] += math.cos(yk[3])
        raan = yk[4] + rn * t
        alpha = yk[5] + an * t
        sn[1] += math.sin(raan)
        cs[1] += math.cos(raan)
        sn[2] += math.sin(alpha)
        cs[2] += math.cos(alpha)
    x = np.empty(6)
    for c in range(3):
        x[c] = acc[c] / n
        x[3 + c] = math.atan2(sn[c] / n, cs[c] / n)
    return x


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _fit_k(y, dt, field, fit_a_dot, max_iter, step_tol):
    """The weighted least-squares fit (see ``_fit``). Returns (x, cov, rms (6,), iterations, ok)."""
    n = y.shape[0]
    x6 = _initial_guess_k(y, dt, field)
    nparam = 7 if fit_a_dot else 6
    x = np.zeros(nparam)
    for c in range(6):
        x[c] = x6[c]
    s_cov = np.zeros((6, 6))
    scale0 = np.array([100.0, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5])
    floor = np.array([1e-6, 1e-14, 1e-14, 1e-14, 1e-14, 1e-14])
    for c in range(6):
        s_cov[c, c] = scale0[c] ** 2
    jac = np.empty((6, n, nparam))
    res = np.empty((n, 6))
    iterations = 0
    for _outer in range(4):
        c_low, ok = _cholesky_k(s_cov)
        if not ok:
            return x, np.zeros((nparam, nparam)), np.zeros(6), iterations, False
        # chord method: the first iteration's Jacobian and normal matrix serve the pass
        _jacobian_k(x, dt, field, jac)
        _whiten_rows_k(c_low, jac, n, nparam)
        scaled, d, ok = _scaled_k(_normal_k(jac))
        s_low, ok_low = _cholesky_k(scaled)
        if not (ok and ok_low):
            return x, np.zeros((nparam, nparam)), np.zeros(6), iterations, False
        if _outer == 3:
            break         # the fourth: the covariance, at the solution
        for _ in range(max_iter):
            iterations += 1
            _residuals_k(y, x, dt, field, res)
            rhs = _rhs_k(jac, c_low, res)
            for q in range(nparam):
                rhs[q] /= d[q]
            dx = _cho_solve_k(s_low, rhs)
            small = True
            for a in range(nparam):
                dx[a] /= d[a]
                x[a] += dx[a]
                # converged when the step is far below any physical resolution (mm, 1e-10 rad)
                small = small and abs(dx[a]) <= step_tol[a]
            if small:
                break
        _residuals_k(y, x, dt, field, res)
        dof = max(n - nparam / 6.0, 1.0)
        s_cov = np.zeros((6, 6))
        for a in range(6):
            for b in range(6):
                if n >= 20 or a == b:
                    s = 0.0
                    for k in range(n):
                        s += res[k, a] * res[k, b]
                    s_cov[a, b] = s / dof
            # a zero residual (noise-free input) keeps a tiny floor
            s_cov[a, a] += floor[a] ** 2
    cov = np.empty((nparam, nparam))
    e = np.zeros(nparam)
    for b in range(nparam):
        for a in range(nparam):
            e[a] = 1.0 if a == b else 0.0
        col = _cho_solve_k(s_low, e)
        for a in range(nparam):
            cov[a, b] = col[a] / (d[a] * d[b])
    _residuals_k(y, x, dt, field, res)
    rms = np.zeros(6)
    for c in range(6):
        s = 0.0
        for k in range(n):
            s += res[k, c] * res[k, c]
        rms[c] = math.sqrt(s / n)
    return x, cov, rms, iterations, True
