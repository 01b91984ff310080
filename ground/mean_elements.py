"""Mean orbital elements by the Eckstein-Hechler theory (zonal harmonics J2..J6).

Theory
------
Eckstein, M. C. and Hechler, F. (1970), "A reliable derivation of the perturbations due to
any zonal and tesseral harmonics of the geopotential for nearly-circular satellite
orbits", ESRO SR-13; in the form implemented by Orekit's ``EcksteinHechlerPropagator``
(CS GROUP, Apache-2.0; class ``EHModel``). The theory is written in non-singular
"circular" elements ``(a, ex, ey, i, raan, alpha_M)`` with ``ex = e cos(argp)``,
``ey = e sin(argp)`` and the mean argument of latitude ``alpha_M = argp + M``, so it has
no singularity at e = 0: it suits our near-circular orbit (e ~ 0.002), where the
classical Brouwer-Lyddane inversion fails to converge on many states. It includes the
J2^2 secular terms, J3/J5 long-period (frozen-eccentricity) terms and first-order short
periodic terms in J2..J6. Validity: e < 0.1 (accuracy degrades above e ~ 0.005),
inclination neither equatorial nor critical (63.4 deg): both are rejected here with
``ValueError``.

Mean -> osculating is analytical (the theory's short-periodic terms at dt = 0).
Osculating -> mean is a fixed-point iteration on the circular elements, started from the
osculating elements, converged to 1e-12 relative (a, e) and 1e-12 * 2 pi rad (angles).
The osculating circular elements of a Cartesian state are its two-body elements (as in
Orekit's ``computeMeanOrbit``).

Units: SI and radians. The zonal coefficients are unnormalised J_n (positive J2),
with ``mu`` and the reference radius of the same gravity model (EGM96 by default).

Vectorised over arrays of states. The batch osculating -> mean inversion runs in a numba
kernel (a compiled loop with per-state convergence); the same scalar kernel evaluates the
short-periodic terms for numpy arrays in ``mean_to_osculating``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from interfaces.astro import elements as _el
from interfaces.astro.constants import J_ZONALS_EGM96, MU_EARTH_M3_S2, R_EARTH_EGM96_M

THEORY_NAME = "Eckstein-Hechler (J2-J6 zonals; Orekit EcksteinHechlerPropagator form)"
TWO_PI = 2.0 * math.pi

__all__ = [
    "THEORY_NAME", "ZonalField", "EGM96_ZONALS", "J2_ONLY_EGM96", "MeanElements",
    "mean_to_osculating_circular", "mean_to_osculating", "osculating_to_mean", "osculating_to_mean_array",
    "osculating_circular_from_cartesian", "secular_rates", "propagate_mean",
]


@dataclass(frozen=True, slots=True)
class ZonalField:
    """Zonal gravity field for the theory: mu (m^3/s^2), reference radius (m), J2..J6 (-)."""

    mu_m3_s2: float
    r_ref_m: float
    j2: float
    j3: float = 0.0
    j4: float = 0.0
    j5: float = 0.0
    j6: float = 0.0

    def args(self) -> tuple:
        """``(mu, r_ref, c20..c60)`` with unnormalised C_n0 = -J_n, for the kernels."""
        return (self.mu_m3_s2, self.r_ref_m, -self.j2, -self.j3, -self.j4, -self.j5, -self.j6)


#: EGM96 zonals J2..J6 (the default for ground processing).
EGM96_ZONALS = ZonalField(MU_EARTH_M3_S2, R_EARTH_EGM96_M, *(J_ZONALS_EGM96[n] for n in range(2, 7)))
#: J2 only (for validation against a J2-only truth).
J2_ONLY_EGM96 = ZonalField(MU_EARTH_M3_S2, R_EARTH_EGM96_M, J_ZONALS_EGM96[2])


@dataclass(frozen=True, slots=True)
class MeanElements:
    """Mean elements (arrays of equal shape, or scalars).

    ``alpha_rad`` is the mean argument of latitude u = argp + M (rad). Classical elements
    are derived properties; ``argp_rad`` is 0 when e == 0.
    """

    a_m: np.ndarray
    ex: np.ndarray
    ey: np.ndarray
    i_rad: np.ndarray
    raan_rad: np.ndarray
    alpha_rad: np.ndarray

    @property
    def e(self):
        return np.hypot(self.ex, self.ey)

    @property
    def argp_rad(self):
        return _el.wrap_2pi(np.where(self.e > 0, np.arctan2(self.ey, self.ex), 0.0))

    @property
    def M_rad(self):
        return _el.wrap_2pi(self.alpha_rad - self.argp_rad)

    @property
    def u_rad(self):
        """Mean argument of latitude (rad), wrapped to [0, 2 pi)."""
        return _el.wrap_2pi(self.alpha_rad)

    def as_tuple(self) -> tuple:
        return (self.a_m, self.ex, self.ey, self.i_rad, self.raan_rad, self.alpha_rad)

    def as_dict(self) -> dict:
        """All outputs: a, e, i, raan, argp, M, u (= alpha), ex, ey (SI, rad)."""
        return {"a_m": self.a_m, "e": self.e, "i_rad": self.i_rad, "raan_rad": _el.wrap_2pi(self.raan_rad),
                "argp_rad": self.argp_rad, "M_rad": self.M_rad, "u_rad": self.u_rad,
                "ex": self.ex, "ey": self.ey}


# ------------------------------------------------------------------ theory kernel
# Written with elementwise operations only (no branches), compiled by numba both for float
# scalars (inside the batch inversion loop) and for 1-D float arrays (numpy-style calls).

@numba.njit(cache=True, error_model="numpy")
def _coefficients(a, i, mu, rref, c20, c30, c40, c50, c60):
    """Theory coefficients for mean a (m) and i (rad). Returns a tuple (see unpacking)."""
    q = rref / a
    q2 = q * q
    g2 = c20 * q2
    g3 = c30 * q2 * q
    g4 = c40 * q2 * q2
    g5 = c50 * q2 * q2 * q
    g6 = c60 * q2 * q2 * q2
    ci = np.cos(i)
    si = np.sin(i)
    s2 = si * si
    s4 = s2 * s2
    s6 = s2 * s4
    n0 = np.sqrt(mu / a) / a
    # secular rates (in units of the Keplerian mean motion n0)
    rdpom = -0.75 * g2 * (4.0 - 5.0 * s2)
    rdpomp = (7.5 * g4 * (1.0 - 31.0 / 8.0 * s2 + 49.0 / 16.0 * s4)
              - 13.125 * g6 * (1.0 - 8.0 * s2 + 129.0 / 8.0 * s4 - 297.0 / 32.0 * s6))
    k = 3.0 / (32.0 * rdpom)
    eps1 = k * g4 * s2 * (30.0 - 35.0 * s2) - 175.0 * k * g6 * s2 * (1.0 - 3.0 * s2 + 2.0625 * s4)
    k = 3.0 * si / (8.0 * rdpom)
    eps2 = k * g3 * (4.0 - 5.0 * s2) - k * g5 * (10.0 - 35.0 * s2 + 26.25 * s4)
    raan_rate = ci * (1.5 * g2 - 2.25 * g2 * g2 * (2.5 - 19.0 / 6.0 * s2)
                      + 0.9375 * g4 * (7.0 * s2 - 4.0)
                      + 3.28125 * g6 * (2.0 - 9.0 * s2 + 8.25 * s4))
    rdl = 1.0 - 1.5 * g2 * (3.0 - 4.0 * s2)
    alpha_rate = (rdl + 2.25 * g2 * g2 * (9.0 - 263.0 / 12.0 * s2 + 341.0 / 24.0 * s4)
                  + 15.0 / 16.0 * g4 * (8.0 - 31.0 * s2 + 24.5 * s4)
                  + 105.0 / 32.0 * g6 * (-10.0 / 3.0 + 25.0 * s2 - 48.75 * s4 + 27.5 * s6))
    return (n0, rdpom + rdpomp, eps1, eps2, raan_rate, alpha_rate, rdl, g2, g3, g4, g5, g6, si, ci, s2, s4, s6,
            rdpom)


@numba.njit(cache=True, error_model="numpy")
def _short_periodic(a, ex, ey, i, raan, alpha, mu, rref, c20, c30, c40, c50, c60):
    """Osculating circular elements from mean ones at the same instant (theory at dt = 0)."""
    (n0, _apsidal, _eps1, eps2, _rr, _ar, rdl, g2, g3, g4, g5, g6, si, ci, s2, s4, s6,
     rdpom) = _coefficients(a, i, mu, rref, c20, c30, c40, c50, c60)
    qq = -1.5 * g2 / rdl
    qa = 0.75 * g2 * g2 * s2
    qb = 0.25 * g4 * s2
    qc = 105.0 / 16.0 * g6 * s2
    qd = -0.75 * g3 * si
    qe = 3.75 * g5 * si
    kh = 0.375 / rdpom
    kl = kh / si

    cl1 = np.cos(alpha)
    sl1 = np.sin(alpha)
    cl2 = cl1 * cl1 - sl1 * sl1
    sl2 = 2.0 * cl1 * sl1
    cl3 = cl2 * cl1 - sl2 * sl1
    sl3 = cl2 * sl1 + sl2 * cl1
    cl4 = cl3 * cl1 - sl3 * sl1
    sl4 = cl3 * sl1 + sl3 * cl1
    cl5 = cl4 * cl1 - sl4 * sl1
    sl5 = cl4 * sl1 + sl4 * cl1
    cl6 = cl5 * cl1 - sl5 * sl1

    # semi-major axis
    da = (qq * (2.0 - 3.5 * s2) * ex * cl1
          + qq * (2.0 - 2.5 * s2) * ey * sl1
          + (qd * (4.0 - 5.0 * s2) + qe * (2.625 * s4 - 3.5 * s2 + 1.0)) * sl1
          + (qq * s2 + qa * 7.0 * (2.0 - 3.0 * s2) + qb * (15.0 - 17.5 * s2)
             + qc * (3.0 * s2 - 1.0 - 33.0 / 16.0 * s4)) * cl2
          + qq * 3.5 * s2 * (ex * cl3 + ey * sl3)
          + (qd * 5.0 / 3.0 * s2 + qe * 7.0 / 6.0 * s2 * (1.0 - 1.125 * s2)) * sl3
          + (qa * s2 + qb * 4.375 * s2 + qc * 0.75 * (1.1 * s4 - s2)) * cl4
          + qe * 21.0 / 80.0 * s4 * sl5
          + qc * -11.0 / 80.0 * s4 * cl6)
    # eccentricity vector
    e4 = qq * 17.0 / 8.0 * s2
    dex = (qq * (1.0 - 1.25 * s2) * cl1
           + qq * 0.5 * (3.0 - 5.0 * s2) * ex * cl2
           + qq * (2.0 - 1.5 * s2) * ey * sl2
           + qq * 7.0 / 12.0 * s2 * cl3
           + e4 * (ex * cl4 + ey * sl4))
    dey = (qq * (1.0 - 1.75 * s2) * sl1
           + qq * (1.0 - 3.0 * s2) * ex * sl2
           + qq * (2.0 * s2 - 1.5) * ey * cl2
           + qq * 7.0 / 12.0 * s2 * sl3
           + e4 * (ex * sl4 - ey * cl4))
    # node
    k = -qq * ci
    qh = (ey - eps2) * kh
    ql = ex * kl
    draan = (3.5 * k * ex * sl1 - 2.5 * k * ey * cl1 - 0.5 * k * sl2
             + 7.0 / 6.0 * k * (ey * cl3 - ex * sl3)
             + ql * (g3 * ci * (4.0 - 15.0 * s2) - 2.5 * g5 * ci * (4.0 - 42.0 * s2 + 52.5 * s4)))
    # inclination
    k = 0.5 * qq * si * ci
    di = (k * ey * sl1 - k * ex * cl1 + k * cl2 + k * 7.0 / 3.0 * (ex * cl3 + ey * sl3)
          + qh * (-g3 * ci * (4.0 - 5.0 * s2) + 2.5 * g5 * ci * (4.0 - 14.0 * s2 + 10.5 * s4)))
    # mean argument of latitude
    dl = (qq * (7.0 - 77.0 / 8.0 * s2) * ex * sl1
          + qq * (55.0 / 8.0 * s2 - 7.5) * ey * cl1
          + qq * (1.25 * s2 - 0.5) * sl2
          + qq * (77.0 / 24.0 * s2 - 7.0 / 6.0) * (ex * sl3 - ey * cl3)
          + ql * (g3 * (53.0 * s2 - 4.0 - 57.5 * s4)
                  + 2.5 * g5 * (4.0 - 96.0 * s2 + 269.5 * s4 - 183.75 * s6)))
    return (a * (1.0 + da), ex + dex, ey + dey, i + di, raan + draan, alpha + dl)


def _check_domain(a, e, i, rref):
    s2 = np.sin(i) ** 2
    for j, bad in enumerate((s2 < 1e-10, np.abs(s2 - 0.8) < 1e-3, e > 0.1, a < rref)):
        if np.any(bad):
            raise ValueError(_DOMAIN_ERRORS[j])


# ------------------------------------------------------------------ numba kernels


#: One state's wrap to [-pi, pi) and two-body elements, compiled from the shared scalar kernels.
_norm_angle = numba.njit(cache=True, error_model="numpy")(_el.wrap_pi_one)
_circ_from_rv = numba.njit(cache=True, error_model="numpy")(_el.circular_elements_one)


@numba.njit(cache=True, error_model="numpy")
def _osc_to_mean_one(k, r, v, mu, rref, c20, c30, c40, c50, c60, tol, max_iter, out, iters):
    """Mean elements of state k into out[k] (iterations into iters[k])."""
    oa, oex, oey, oi, oraan, _, oal = _circ_from_rv(r[k, 0], r[k, 1], r[k, 2], v[k, 0], v[k, 1], v[k, 2], mu)
    ma, mex, mey, mi, mraan, mal = oa, oex, oey, oi, oraan, oal
    th_a = tol * (1.0 + abs(oa))
    th_e = tol * (1.0 + math.sqrt(oex * oex + oey * oey))
    th_ang = tol * TWO_PI
    it = 0
    while it < max_iter:
        it += 1
        pa, pex, pey, pi_, praan, pal = _short_periodic(ma, mex, mey, mi, mraan, mal, mu, rref,
                                                        c20, c30, c40, c50, c60)
        da = oa - pa
        dex = oex - pex
        dey = oey - pey
        di = oi - pi_
        draan = _norm_angle(oraan - praan)
        dal = _norm_angle(oal - pal)
        ma += da
        mex += dex
        mey += dey
        mi += di
        mraan += draan
        mal += dal
        if (abs(da) < th_a and abs(dex) < th_e and abs(dey) < th_e and abs(di) < th_ang
                and abs(draan) < th_ang and abs(dal) < th_ang):
            break
    out[k, 0] = ma
    out[k, 1] = mex
    out[k, 2] = mey
    out[k, 3] = mi
    out[k, 4] = mraan - TWO_PI * math.floor(mraan / TWO_PI)
    out[k, 5] = mal - TWO_PI * math.floor(mal / TWO_PI)
    iters[k] = it


# Threads pay off only on big batches: one contact's ~180 fixes took 5 ms through the
# thread pool (and oversubscribe the 2 cores the SIL processes share) vs ~50 us serially.
# Two functions, not one compiled twice: numba's cache keys a function by name and line
# (not by the parallel flag), so one function compiled both ways shared one cache entry and
# the serial caller loaded the threaded code (or the reverse) from a previous run.
@numba.njit(cache=True, nogil=True, error_model="numpy")
def _osc_to_mean_serial(r, v, mu, rref, c20, c30, c40, c50, c60, tol, max_iter, out, iters):
    for k in range(r.shape[0]):
        _osc_to_mean_one(k, r, v, mu, rref, c20, c30, c40, c50, c60, tol, max_iter, out, iters)


@numba.njit(cache=True, parallel=True, error_model="numpy")
def _osc_to_mean_parallel(r, v, mu, rref, c20, c30, c40, c50, c60, tol, max_iter, out, iters):
    for k in numba.prange(r.shape[0]):
        _osc_to_mean_one(k, r, v, mu, rref, c20, c30, c40, c50, c60, tol, max_iter, out, iters)


PARALLEL_MIN_STATES = 20_000


def _osc_to_mean_kernel(r, v, mu, rref, c20, c30, c40, c50, c60, tol, max_iter, out, iters):
    kernel = _osc_to_mean_parallel if r.shape[0] >= PARALLEL_MIN_STATES else _osc_to_mean_serial
    kernel(r, v, mu, rref, c20, c30, c40, c50, c60, tol, max_iter, out, iters)


# ------------------------------------------------------------------ public API
def mean_to_osculating_circular(mean: MeanElements, field: ZonalField = EGM96_ZONALS) -> tuple:
    """Osculating circular elements ``(a, ex, ey, i, raan, alpha_M)`` from mean ones (same instant)."""
    arrays = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in mean.as_tuple()))
    shape = arrays[0].shape
    a, ex, ey, i, raan, alpha = (np.ascontiguousarray(x).reshape(-1) for x in arrays)
    _check_domain(a, np.hypot(ex, ey), i, field.r_ref_m)
    out = _short_periodic(a, ex, ey, i, raan, alpha, *field.args())
    return tuple(x.reshape(shape) for x in out)


def _cartesian_from_circular(a, ex, ey, i, raan, alpha_m, mu):
    e = np.hypot(ex, ey)
    argp = np.where(e > 0, np.arctan2(ey, ex), 0.0)
    nu = _el.mean_to_true(alpha_m - argp, e)
    return _el.keplerian_to_cartesian(a, e, i, raan, argp, nu, mu)


def mean_to_osculating(mean: MeanElements, field: ZonalField = EGM96_ZONALS):
    """Osculating Cartesian state ``(r_m, v_m_s)``, shape (..., 3), from mean elements (analytical)."""
    osc = mean_to_osculating_circular(mean, field)
    return _cartesian_from_circular(*osc, field.mu_m3_s2)


def osculating_circular_from_cartesian(r_m, v_m_s, mu=MU_EARTH_M3_S2) -> tuple:
    """Two-body circular elements ``(a, ex, ey, i, raan, alpha_M)`` of Cartesian states (vectorised)."""
    k = _el.cartesian_to_keplerian(r_m, v_m_s, mu)
    ex = k["e"] * np.cos(k["argp_rad"])
    ey = k["e"] * np.sin(k["argp_rad"])
    return (k["a_m"], ex, ey, k["i_rad"], k["raan_rad"], _el.wrap_2pi(k["argp_rad"] + k["M_rad"]))


def osculating_to_mean(r_m, v_m_s, field: ZonalField = EGM96_ZONALS, tol: float = 1e-12,
                       max_iter: int = 50, return_iterations: bool = False):
    """Mean elements of osculating Cartesian states by fixed-point iteration.

    Parameters
    ----------
    r_m, v_m_s : array_like, shape (3,) or (N, 3)
        Position (m) and velocity (m/s), GCRF (any inertial frame with z along the
        Earth's axis of figure to the accuracy wanted).
    field : ZonalField
        mu, reference radius and J2..J6 of the theory.
    tol : float
        Convergence threshold, relative for a and e, times 2 pi rad for the angles.
    max_iter : int
        Iteration cap; states that do not converge raise ``RuntimeError``.

    Returns
    -------
    MeanElements
        Arrays of shape (N,) (or scalars for a single state). With ``return_iterations``,
        also the iteration counts.
    """
    r = np.asarray(r_m, dtype=float)
    single = r.ndim == 1
    out, iters = osculating_to_mean_array(r_m, v_m_s, field, tol, max_iter)
    cols = [out[:, k] for k in range(6)]
    if single:
        cols = [c[0] for c in cols]
    mean = MeanElements(*cols)
    return (mean, iters) if return_iterations else mean


_DOMAIN_ERRORS = ("Eckstein-Hechler: equatorial orbit (sin^2 i < 1e-10)",
                  "Eckstein-Hechler: critical inclination (|sin^2 i - 4/5| < 1e-3)",
                  "Eckstein-Hechler: eccentricity above 0.1",
                  "Eckstein-Hechler: semi-major axis below the reference radius")


@numba.njit(cache=True, error_model="numpy")
def _state_check_k(r, v):
    """0, or 1 (a non-finite state), or 2 (an equatorial or degenerate one: sin^2 i < 1e-10)."""
    code = 0
    for k in range(r.shape[0]):
        for c in range(3):
            if not (np.isfinite(r[k, c]) and np.isfinite(v[k, c])):
                return 1
    for k in range(r.shape[0]):
        hx = r[k, 1] * v[k, 2] - r[k, 2] * v[k, 1]
        hy = r[k, 2] * v[k, 0] - r[k, 0] * v[k, 2]
        hz = r[k, 0] * v[k, 1] - r[k, 1] * v[k, 0]
        h = math.sqrt(hx * hx + hy * hy + hz * hz)
        if not h > 0.0 or 1.0 - (hz / h) ** 2 < 1e-10:
            code = 2
    return code


@numba.njit(cache=True, error_model="numpy")
def _domain_check_k(out, iters, rref, max_iter):
    """-1 if fine; 0-3 the first ``_check_domain`` test failed (in its order); 4 some state did
    not converge or is not finite (``iters`` at ``max_iter``)."""
    bad = np.zeros(5, dtype=np.bool_)
    for k in range(out.shape[0]):
        s2 = math.sin(out[k, 3]) ** 2
        bad[0] |= s2 < 1e-10
        bad[1] |= abs(s2 - 0.8) < 1e-3
        bad[2] |= math.sqrt(out[k, 1] ** 2 + out[k, 2] ** 2) > 0.1
        bad[3] |= out[k, 0] < rref
        bad[4] |= iters[k] >= max_iter
        for c in range(6):
            bad[4] |= not np.isfinite(out[k, c])
    for j in range(5):
        if bad[j]:
            return j
    return -1


def osculating_to_mean_array(r_m, v_m_s, field: ZonalField = EGM96_ZONALS, tol: float = 1e-12,
                             max_iter: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """``osculating_to_mean`` as one array ``(N, 6)`` of ``(a, ex, ey, i, raan, alpha)`` (SI, rad;
    raan and alpha in ``[0, 2 pi)``) and the iteration counts ``(N,)``: the same numbers
    without the per-call numpy overhead (the ground converts one contact's fixes at a time)."""
    r = np.asarray(r_m, dtype=float)
    v = np.asarray(v_m_s, dtype=float)
    r2 = np.ascontiguousarray(r.reshape(-1, 3))
    v2 = np.ascontiguousarray(v.reshape(-1, 3))
    if r2.shape != v2.shape:
        raise ValueError("r_m and v_m_s must have the same shape (N, 3)")
    code = _state_check_k(r2, v2)
    if code == 1:
        raise ValueError("non-finite state")
    if code == 2:
        raise ValueError("Eckstein-Hechler: equatorial or degenerate state (sin^2 i < 1e-10)")
    out = np.empty((r2.shape[0], 6))
    iters = np.empty(r2.shape[0], dtype=np.int64)
    _osc_to_mean_kernel(r2, v2, *field.args(), float(tol), int(max_iter), out, iters)
    code = _domain_check_k(out, iters, field.r_ref_m, int(max_iter))
    if 0 <= code < 4:
        raise ValueError(_DOMAIN_ERRORS[code])
    if code == 4:
        n_bad = int(np.sum(iters >= max_iter))
        raise RuntimeError(f"Eckstein-Hechler inversion did not converge for {n_bad} states")
    return out, iters


def _rates(a, i, field):
    """(n0, apsidal, eps1, eps2, raan_rate, alpha_rate) for arrays a, i of any shape."""
    a, i = np.broadcast_arrays(a, i)
    shape = a.shape
    c = _coefficients(np.ascontiguousarray(a, dtype=float).reshape(-1),
                      np.ascontiguousarray(i, dtype=float).reshape(-1), *field.args())
    return tuple(x.reshape(shape) if shape else x[0] for x in c[:6])


def secular_rates(mean: MeanElements, field: ZonalField = EGM96_ZONALS) -> dict:
    """Secular rates of the theory for mean elements (rad/s).

    Returns ``raan_dot_rad_s`` (node), ``alpha_dot_rad_s`` (mean argument of latitude u),
    ``apsidal_rate_rad_s`` (rotation rate of the eccentricity vector about the frozen
    point), ``argp_dot_rad_s`` and ``M_dot_rad_s`` (equal to the apsidal rate and
    ``alpha_dot - apsidal`` when e is far from the frozen eccentricity), ``n0_rad_s``
    (Keplerian mean motion), and the frozen-eccentricity offsets ``eps1, eps2``
    (the e-vector circles about (0, eps2)). a and i have no secular drift in the theory.
    """
    a = np.asarray(mean.a_m, dtype=float)
    i = np.asarray(mean.i_rad, dtype=float)
    n0, apsidal, eps1, eps2, raan_rate, alpha_rate = _rates(a, i, field)
    return {"n0_rad_s": n0, "raan_dot_rad_s": raan_rate * n0, "alpha_dot_rad_s": alpha_rate * n0,
            "apsidal_rate_rad_s": apsidal * n0, "argp_dot_rad_s": apsidal * n0,
            "M_dot_rad_s": (alpha_rate - apsidal) * n0, "eps1": eps1, "eps2": eps2,
            "a_dot_m_s": np.zeros_like(a), "i_dot_rad_s": np.zeros_like(a)}


def propagate_mean(mean: MeanElements, dt_s, field: ZonalField = EGM96_ZONALS) -> MeanElements:
    """Mean elements ``dt_s`` (s, broadcastable) later, by the theory's secular and long-period model.

    a and i are constant; raan and alpha drift linearly; the eccentricity vector turns on
    the theory's ellipse about the frozen point (0, eps2) at the apsidal rate.
    """
    a = np.asarray(mean.a_m, dtype=float)
    i = np.asarray(mean.i_rad, dtype=float)
    ex = np.asarray(mean.ex, dtype=float)
    ey = np.asarray(mean.ey, dtype=float)
    dt = np.asarray(dt_s, dtype=float)
    n0, apsidal, eps1, eps2, raan_rate, alpha_rate = _rates(a, i, field)
    x = n0 * apsidal * dt
    cx, sx = np.cos(x), np.sin(x)
    exm = cx * ex + sx * (eps2 - (1.0 - eps1) * ey)
    eym = sx * (1.0 + eps1) * ex + cx * (ey - eps2) + eps2
    shape = np.broadcast_shapes(a.shape, dt.shape)
    return MeanElements(np.broadcast_to(a, shape).copy(), exm, eym, np.broadcast_to(i, shape).copy(),
                        mean.raan_rad + raan_rate * n0 * dt, mean.alpha_rad + alpha_rate * n0 * dt)
