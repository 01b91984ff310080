"""Two-body orbital elements: Keplerian <-> Cartesian, anomalies, non-singular elements.

All functions are vectorised with numpy broadcasting: scalars or arrays of any shape for
the element inputs; Cartesian vectors carry a trailing axis of length 3, shape ``(..., 3)``.
SI units and radians throughout; the frame is whatever inertial frame the state is in
(GCRF in this project). Angles returned are wrapped to ``[0, 2*pi)``.

Conventions and formulas: Vallado, *Fundamentals of Astrodynamics and Applications*,
4th ed., algorithms 9 (RV2COE) and 10 (COE2RV), and the standard Kepler-equation
relations (Vallado section 2.2). Only elliptic orbits (0 <= e < 1) are supported. For
circular or equatorial orbits the classical angles are undefined; we then follow the usual
convention (omega = 0 when e == 0, raan = 0 when i == 0) so that the argument of
latitude ``u = omega + nu`` and the non-singular elements stay well defined.

Non-singular elements (for near-circular orbits): ``(a, ex, ey, i, raan, u)`` with
``ex = e cos(omega)``, ``ey = e sin(omega)`` and ``u = omega + nu`` (true argument of
latitude) or ``alpha = omega + M`` (mean argument of latitude).
"""
from __future__ import annotations

import math

import numpy as np

from interfaces.astro.constants import MU_EARTH_M3_S2

TWO_PI = 2.0 * np.pi

__all__ = [
    "wrap_2pi", "wrap_pi",
    "mean_to_eccentric", "eccentric_to_mean", "eccentric_to_true", "true_to_eccentric",
    "mean_to_true", "true_to_mean",
    "keplerian_to_cartesian", "cartesian_to_keplerian",
    "keplerian_to_nonsingular", "nonsingular_to_keplerian",
    "argument_of_latitude", "argument_of_latitude_one", "circular_elements_one",
]


def wrap_2pi(angle_rad):
    """Wrap angles (rad) to ``[0, 2*pi)``."""
    out = np.mod(angle_rad, TWO_PI)
    # np.mod can return exactly 2*pi for tiny negative inputs
    return np.where(out >= TWO_PI, 0.0, out)


def wrap_pi_one(x: float) -> float:
    """Wrap one angle (rad) to ``[-pi, pi)``: plain ``math``, for per-sample callers (flight)
    and for compiled kernels (``numba.njit(wrap_pi_one)`` in ``ground.mean_elements``)."""
    return (x + math.pi) % TWO_PI - math.pi


def wrap_pi(angle_rad):
    """Wrap angles (rad) to ``[-pi, pi)``: a Python float stays a float, anything else is an array.

    Both paths compute ``(x + pi) mod 2 pi - pi`` (``%`` and ``np.mod`` round the same way).
    """
    if isinstance(angle_rad, float):
        return wrap_pi_one(angle_rad)
    return np.mod(np.asarray(angle_rad) + np.pi, TWO_PI) - np.pi


# ---------------------------------------------------------------- anomalies
def mean_to_eccentric(m_rad, e, tol=1e-15, max_iter=30):
    """Solve Kepler's equation ``M = E - e sin E`` for E (rad), elliptic orbits.

    Newton iteration from the starter ``E0 = M + e sin M`` (good for small e; for large
    e the starter ``pi`` is used), vectorised; converges in a few iterations for e < 0.9.

    Parameters
    ----------
    m_rad : array_like
        Mean anomaly (rad).
    e : array_like
        Eccentricity (-), 0 <= e < 1.
    """
    m = np.asarray(m_rad, dtype=float)
    e = np.asarray(e, dtype=float)
    mw = wrap_pi(m)
    ecc_anom = np.where(e < 0.8, mw + e * np.sin(mw), np.pi * np.sign(mw + (mw == 0)))
    for _ in range(max_iter):
        f = ecc_anom - e * np.sin(ecc_anom) - mw
        d = f / (1.0 - e * np.cos(ecc_anom))
        ecc_anom = ecc_anom - d
        if np.all(np.abs(d) < tol):
            break
    return ecc_anom + (m - mw)


def eccentric_to_mean(ecc_rad, e):
    """Mean anomaly (rad) from eccentric anomaly (rad): ``M = E - e sin E``."""
    ecc_rad = np.asarray(ecc_rad, dtype=float)
    return ecc_rad - e * np.sin(ecc_rad)


def eccentric_to_true(ecc_rad, e):
    """True anomaly (rad) from eccentric anomaly (rad), continuous in E (same revolution)."""
    ecc_rad = np.asarray(ecc_rad, dtype=float)
    e = np.asarray(e, dtype=float)
    beta = e / (1.0 + np.sqrt(1.0 - e * e))
    return ecc_rad + 2.0 * np.arctan2(beta * np.sin(ecc_rad), 1.0 - beta * np.cos(ecc_rad))


def true_to_eccentric(nu_rad, e):
    """Eccentric anomaly (rad) from true anomaly (rad), continuous in nu."""
    nu_rad = np.asarray(nu_rad, dtype=float)
    e = np.asarray(e, dtype=float)
    beta = e / (1.0 + np.sqrt(1.0 - e * e))
    return nu_rad - 2.0 * np.arctan2(beta * np.sin(nu_rad), 1.0 + beta * np.cos(nu_rad))


def mean_to_true(m_rad, e):
    """True anomaly (rad) from mean anomaly (rad)."""
    return eccentric_to_true(mean_to_eccentric(m_rad, e), e)


def true_to_mean(nu_rad, e):
    """Mean anomaly (rad) from true anomaly (rad)."""
    return eccentric_to_mean(true_to_eccentric(nu_rad, e), e)


# ---------------------------------------------------------------- Cartesian
def keplerian_to_cartesian(a_m, e, i_rad, raan_rad, argp_rad, nu_rad, mu=MU_EARTH_M3_S2):
    """Position and velocity from classical elements (Vallado algorithm 10, COE2RV).

    Parameters
    ----------
    a_m : array_like
        Semi-major axis (m).
    e : array_like
        Eccentricity (-), 0 <= e < 1.
    i_rad, raan_rad, argp_rad, nu_rad : array_like
        Inclination, right ascension of the ascending node, argument of perigee, true
        anomaly (rad).
    mu : float
        Gravitational parameter (m^3/s^2).

    Returns
    -------
    r_m, v_m_s : ndarray, shape (..., 3)
        Position (m) and velocity (m/s) in the inertial frame of the elements.
    """
    a, e, i, raan, argp, nu = np.broadcast_arrays(
        *(np.asarray(x, dtype=float) for x in (a_m, e, i_rad, raan_rad, argp_rad, nu_rad)))
    p = a * (1.0 - e * e)
    u = argp + nu
    r = p / (1.0 + e * np.cos(nu))
    sqrt_mu_p = np.sqrt(mu / p)
    cu, su = np.cos(u), np.sin(u)
    co, so = np.cos(raan), np.sin(raan)
    ci, si = np.cos(i), np.sin(i)
    # unit vectors of the orbital plane: radial direction at u and the one 90 deg ahead
    px = co * cu - so * su * ci
    py = so * cu + co * su * ci
    pz = su * si
    qx = -co * su - so * cu * ci
    qy = -so * su + co * cu * ci
    qz = cu * si
    vr = sqrt_mu_p * e * np.sin(nu)
    vt = sqrt_mu_p * (1.0 + e * np.cos(nu))
    r_m = np.stack([r * px, r * py, r * pz], axis=-1)
    v_m_s = np.stack([vr * px + vt * qx, vr * py + vt * qy, vr * pz + vt * qz], axis=-1)
    return r_m, v_m_s


def _node_frame(r, v):
    """Angular momentum ``h``, ``|h|``, the node ``raan`` (0 for an equatorial orbit), its
    ``(cos, sin)``, the in-plane unit vector ``q = h_hat x p`` (``p`` along the node line) and
    the argument of latitude ``u = atan2(r.q, r.p)`` (unwrapped) of states ``(..., 3)``."""
    h = np.cross(r, v)
    hn = np.linalg.norm(h, axis=-1)
    # node vector n = z x h
    nx, ny = -h[..., 1], h[..., 0]
    nn = np.hypot(nx, ny)
    equatorial = nn < 1e-12 * hn
    raan = np.where(equatorial, 0.0, np.arctan2(ny, nx))
    cO, sO = np.cos(raan), np.sin(raan)
    # in-plane basis: p along the node line, q = (h/|h|) x p
    hx, hy, hz = (h[..., k] / hn for k in range(3))
    qx = hy * 0.0 - hz * sO
    qy = hz * cO - hx * 0.0
    qz = hx * sO - hy * cO
    u = np.arctan2(r[..., 0] * qx + r[..., 1] * qy + r[..., 2] * qz, r[..., 0] * cO + r[..., 1] * sO)
    return h, hn, raan, (cO, sO), (qx, qy, qz), u


def cartesian_to_keplerian(r_m, v_m_s, mu=MU_EARTH_M3_S2):
    """Classical elements from position and velocity (Vallado algorithm 9, RV2COE).

    Parameters
    ----------
    r_m, v_m_s : array_like, shape (..., 3)
        Position (m) and velocity (m/s), inertial frame.
    mu : float
        Gravitational parameter (m^3/s^2).

    Returns
    -------
    dict of ndarray, shape (...)
        ``a_m, e, i_rad, raan_rad, argp_rad, nu_rad, M_rad, E_rad, u_rad`` (angles in
        [0, 2 pi)); ``u_rad`` is the true argument of latitude ``argp + nu``, computed
        directly from the node line so it stays accurate for e -> 0.
    """
    r = np.asarray(r_m, dtype=float)
    v = np.asarray(v_m_s, dtype=float)
    rn = np.linalg.norm(r, axis=-1)
    v2 = np.einsum("...k,...k->...", v, v)
    rv = np.einsum("...k,...k->...", r, v)
    h, hn, raan, (cO, sO), (qx, qy, qz), u = _node_frame(r, v)
    a = 1.0 / (2.0 / rn - v2 / mu)
    # eccentricity vector
    e_vec = ((v2 - mu / rn)[..., None] * r - rv[..., None] * v) / mu
    e = np.linalg.norm(e_vec, axis=-1)
    i = np.arccos(np.clip(h[..., 2] / hn, -1.0, 1.0))
    # argument of perigee from e-vector components in the (p, q) basis
    ecx = e_vec[..., 0] * cO + e_vec[..., 1] * sO
    ecy = e_vec[..., 0] * qx + e_vec[..., 1] * qy + e_vec[..., 2] * qz
    circular = e < 1e-14
    argp = np.where(circular, 0.0, np.arctan2(ecy, ecx))
    nu = u - argp
    ecc_anom = true_to_eccentric(nu, e)
    m = eccentric_to_mean(ecc_anom, e)
    return {
        "a_m": a, "e": e, "i_rad": i, "raan_rad": wrap_2pi(raan), "argp_rad": wrap_2pi(argp),
        "nu_rad": wrap_2pi(nu), "M_rad": wrap_2pi(m), "E_rad": wrap_2pi(ecc_anom),
        "u_rad": wrap_2pi(u),
    }


def circular_elements_one(rx, ry, rz, vx, vy, vz, mu):
    """Two-body elements of one state: ``(a_m, ex, ey, i_rad, raan_rad, u_rad, alpha_m_rad)``.

    The scalar twin of :func:`cartesian_to_keplerian` (same construction: node from
    ``atan2(h_x, -h_y)``, in-plane basis ``p`` along the node line and ``q = h_hat x p``,
    ``u`` the true and ``alpha_M = argp + M`` the mean argument of latitude, both unwrapped
    within ``(-pi, 2 pi)``; ``argp = 0`` when ``e == 0``). Plain ``math`` on floats: used per
    GNSS fix on board (numpy's small-array overhead was ~140 us a call) and compiled with
    numba by ``ground.mean_elements`` (it must stay numba-compilable).

    Parameters: position (m) and velocity (m/s) components in an inertial frame (GCRF), ``mu``
    (m^3/s^2); equatorial orbits (h_x = h_y = 0) are not supported.
    """
    r = math.sqrt(rx * rx + ry * ry + rz * rz)
    v2 = vx * vx + vy * vy + vz * vz
    rv = rx * vx + ry * vy + rz * vz
    hx = ry * vz - rz * vy
    hy = rz * vx - rx * vz
    hz = rx * vy - ry * vx
    h = math.sqrt(hx * hx + hy * hy + hz * hz)
    a = 1.0 / (2.0 / r - v2 / mu)
    inc = math.acos(min(1.0, max(-1.0, hz / h)))
    raan = math.atan2(hx, -hy)
    co = math.cos(raan)
    so = math.sin(raan)
    ux, uy, uz = hx / h, hy / h, hz / h
    # q = h_hat x p, p = (co, so, 0)
    qx = -uz * so
    qy = uz * co
    qz = ux * so - uy * co
    # eccentricity vector
    c1 = (v2 - mu / r) / mu
    c2 = rv / mu
    evx = c1 * rx - c2 * vx
    evy = c1 * ry - c2 * vy
    evz = c1 * rz - c2 * vz
    ex = evx * co + evy * so
    ey = evx * qx + evy * qy + evz * qz
    u = math.atan2(rx * qx + ry * qy + rz * qz, rx * co + ry * so)
    e = math.sqrt(ex * ex + ey * ey)
    argp = math.atan2(ey, ex) if e > 0.0 else 0.0
    nu = u - argp
    beta = e / (1.0 + math.sqrt(max(0.0, 1.0 - e * e)))  # max: no exception for e >= 1 (garbage in)
    ecc = nu - 2.0 * math.atan2(beta * math.sin(nu), 1.0 + beta * math.cos(nu))
    m = ecc - e * math.sin(ecc)
    return a, ex, ey, inc, raan, u, argp + m


def argument_of_latitude(r_m, v_m_s):
    """True argument of latitude u (rad, ``[0, 2 pi)``) of a state: angle from the ascending node to r.

    One state goes through :func:`circular_elements_one`, arrays through the node frame of
    :func:`cartesian_to_keplerian` (the same construction).
    """
    if np.shape(r_m) == (3,) and np.shape(v_m_s) == (3,):
        rx, ry, rz = map(float, r_m)
        vx, vy, vz = map(float, v_m_s)
        return argument_of_latitude_one(rx, ry, rz, vx, vy, vz)
    return wrap_2pi(_node_frame(np.asarray(r_m, dtype=float), np.asarray(v_m_s, dtype=float))[5])


def argument_of_latitude_one(rx: float, ry: float, rz: float, vx: float, vy: float, vz: float) -> float:
    """True argument of latitude (rad, ``[0, 2 pi)``) of one state (GCRF m, m/s): the ``u`` of
    :func:`circular_elements_one` (the same operations in the same order, so the same number,
    bit for bit; tests/interfaces) without the other elements, wrapped. Plain ``math``: used
    per GNSS fix on board."""
    hx = ry * vz - rz * vy
    hy = rz * vx - rx * vz
    hz = rx * vy - ry * vx
    h = math.sqrt(hx * hx + hy * hy + hz * hz)
    raan = math.atan2(hx, -hy)
    co = math.cos(raan)
    so = math.sin(raan)
    ux, uy, uz = hx / h, hy / h, hz / h
    # q = h_hat x p, p = (co, so, 0)
    qx = -uz * so
    qy = uz * co
    qz = ux * so - uy * co
    return math.atan2(rx * qx + ry * qy + rz * qz, rx * co + ry * so) % TWO_PI


# ---------------------------------------------------------------- non-singular
def keplerian_to_nonsingular(a_m, e, i_rad, raan_rad, argp_rad, anomaly_rad):
    """``(a, ex, ey, i, raan, u)`` from classical elements.

    ``ex = e cos(argp)``, ``ey = e sin(argp)``, ``u = argp + anomaly`` (wrapped): pass the
    true anomaly for the true argument of latitude, the mean anomaly for the mean one.
    """
    argp = np.asarray(argp_rad, dtype=float)
    e = np.asarray(e, dtype=float)
    return (np.asarray(a_m, dtype=float), e * np.cos(argp), e * np.sin(argp),
            np.asarray(i_rad, dtype=float), np.asarray(raan_rad, dtype=float),
            wrap_2pi(argp + anomaly_rad))


def nonsingular_to_keplerian(a_m, ex, ey, i_rad, raan_rad, u_rad):
    """Classical ``(a, e, i, raan, argp, anomaly)`` from non-singular elements.

    The anomaly returned is of the same kind (true or mean) as the ``u`` given.
    ``argp = atan2(ey, ex)``, 0 when e == 0.
    """
    ex = np.asarray(ex, dtype=float)
    ey = np.asarray(ey, dtype=float)
    e = np.hypot(ex, ey)
    argp = np.where(e > 0, np.arctan2(ey, ex), 0.0)
    return (np.asarray(a_m, dtype=float), e, np.asarray(i_rad, dtype=float),
            wrap_2pi(raan_rad), wrap_2pi(argp), wrap_2pi(np.asarray(u_rad) - argp))
