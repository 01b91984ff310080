"""Onboard mean-element astrodynamics: J2 secular rates and finite-burn Gauss effects.

Pure functions on SI floats (no state). Elements are the non-singular mean set
``(a_m, ex, ey, i_rad, raan_rad, u_rad)`` with ``ex = e cos(argp)``, ``ey = e sin(argp)``
and ``u = argp + M`` (mean argument of latitude), the set the ground uplinks
(Eckstein-Hechler mean elements; flight never imports ground, so the first-order J2
secular theory is restated here).

Sources
-------
- J2 secular rates: Vallado, *Fundamentals of Astrodynamics and Applications*, 4th ed.,
  eqs. 9-41 (Omega-dot, omega-dot, M-dot), first order in J2.
- Gauss variational equations, near-circular form (e -> 0) in RSW accelerations
  ``(a_r, a_s, a_w)``: D'Amico & Montenbruck (2006), JGCD 29(3), eq. 5; Vallado eq. 9-24:
  ``da/dt = 2 a_s / n``, ``dex/dt = (sin u a_r + 2 cos u a_s) / v``,
  ``dey/dt = (-cos u a_r + 2 sin u a_s) / v``, ``di/dt = cos u a_w / v``,
  ``dOmega/dt = sin u a_w / (v sin i)``, ``du/dt = n - 2 a_r / v - cos i dOmega/dt``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from interfaces.astro.constants import J2_EGM96, MU_EARTH_M3_S2, R_EARTH_EGM96_M
from interfaces.astro.elements import wrap_pi_one

TWO_PI = 2.0 * math.pi
#: Angle wrapped to [-pi, pi) (rad): the shared definition, named here for ``flight.targets``.
wrap_pi = wrap_pi_one


@dataclass(frozen=True, slots=True)
class MeanState:
    """Mean non-singular elements at ``t_ns`` (SI, rad)."""

    t_ns: int
    a_m: float
    ex: float
    ey: float
    i_rad: float
    raan_rad: float
    u_rad: float


def secular_rates(a_m: float, ex: float, ey: float, i_rad: float,
                  mu: float = MU_EARTH_M3_S2, re: float = R_EARTH_EGM96_M, j2: float = J2_EGM96):
    """First-order J2 secular rates (rad/s): ``(raan_dot, argp_dot, u_dot)``.

    ``u_dot = argp_dot + M_dot`` with ``M_dot = n (1 + 3/4 J2 (Re/p)^2 sqrt(1-e^2) (3 cos^2 i - 1))``.
    """
    e2 = ex * ex + ey * ey
    p = a_m * (1.0 - e2)
    n = math.sqrt(mu / a_m ** 3)
    k = 0.75 * n * j2 * (re / p) ** 2
    c = math.cos(i_rad)
    raan_dot = -2.0 * k * c
    argp_dot = k * (5.0 * c * c - 1.0)
    m_dot = n + k * math.sqrt(1.0 - e2) * (3.0 * c * c - 1.0)
    return raan_dot, argp_dot, argp_dot + m_dot


def propagate(s: MeanState, t_ns: int, **kw) -> MeanState:
    """J2-secular propagation of mean elements to ``t_ns`` (a, i constant; e-vector rotates)."""
    return propagate_with(s, t_ns, secular_rates(s.a_m, s.ex, s.ey, s.i_rad, **kw))


def propagate_with(s: MeanState, t_ns: int, rates: tuple) -> MeanState:
    """:func:`propagate` with the state's secular ``rates`` (``secular_rates`` of ``s``) given:
    a caller propagating one state to many times computes them once (the same numbers)."""
    raan_dot, argp_dot, u_dot = rates
    dt = (t_ns - s.t_ns) * 1e-9
    c, sn = math.cos(argp_dot * dt), math.sin(argp_dot * dt)
    return MeanState(t_ns, s.a_m, c * s.ex - sn * s.ey, sn * s.ex + c * s.ey, s.i_rad,
                     (s.raan_rad + raan_dot * dt) % TWO_PI, (s.u_rad + u_dot * dt) % TWO_PI)


def mean_motion(a_m: float, mu: float = MU_EARTH_M3_S2) -> float:
    """Keplerian mean motion (rad/s)."""
    return math.sqrt(mu / a_m ** 3)


def burn_effect(a_m: float, i_rad: float, u_start_rad: float, duration_s: float, accel_m_s2: float,
                axis: str, mu: float = MU_EARTH_M3_S2, ex: float = 0.0, ey: float = 0.0) -> dict:
    """Change of mean elements by a constant-acceleration arc (near-circular Gauss equations).

    The thrust ``accel_m_s2`` (signed) acts along ``axis`` (R, S or W of the chaser's RSW
    frame) from argument of latitude ``u_start_rad`` for ``duration_s``; the arc sweeps
    ``du = n T``. Integrating the Gauss equations over the arc gives the closed forms
    ``d(ex, ey) = (2 f / (v n)) (sin u2 - sin u1, cos u1 - cos u2)`` for S, and so on: the
    finite arc loses ``sinc(du/2)`` of the impulsive effect on (e, i, Omega).

    Returns a dict of increments ``da_m, dex, dey, di_rad, draan_rad, du_rad, dv_m_s``
    (``du_rad`` is the direct effect only, without the Keplerian drift of the new ``a``,
    which :func:`apply_burn` integrates).
    """
    n = mean_motion(a_m, mu)
    v = n * a_m
    u1 = u_start_rad
    u2 = u_start_rad + n * duration_s
    s1, s2, c1, c2 = math.sin(u1), math.sin(u2), math.cos(u1), math.cos(u2)
    f = accel_m_s2
    out = {"da_m": 0.0, "dex": 0.0, "dey": 0.0, "di_rad": 0.0, "draan_rad": 0.0, "du_rad": 0.0,
           "dv_m_s": abs(f) * duration_s}
    if axis == "S":
        # da/dt = (2 a^2 / h)(p / r) a_s ~ (2 / n)(1 + e cos(nu)) a_s: first order in e
        e_term = (ex * (s2 - s1) - ey * (c2 - c1)) / n
        out["da_m"] = 2.0 * f * (duration_s + e_term) / n
        out["dex"] = 2.0 * f / (v * n) * (s2 - s1)
        out["dey"] = 2.0 * f / (v * n) * (c1 - c2)
    elif axis == "R":
        out["dex"] = f / (v * n) * (c1 - c2)
        out["dey"] = -f / (v * n) * (s2 - s1)
        out["du_rad"] = -2.0 * f * duration_s / v
    elif axis == "W":
        out["di_rad"] = f / (v * n) * (s2 - s1)
        out["draan_rad"] = f / (v * n * math.sin(i_rad)) * (c1 - c2)
        out["du_rad"] = -math.cos(i_rad) * out["draan_rad"]
    else:
        raise ValueError(f"axis must be R, S or W, got {axis!r}")
    return out


def apply_burn(s: MeanState, start_ns: int, stop_ns: int, accel_m_s2: float, axis: str,
               u_start_rad: float | None = None) -> MeanState:
    """State ``s`` (at ``start_ns``) after a burn, at ``stop_ns``.

    ``u_start_rad`` is the argument of latitude at the burn start (defaults to ``s.u_rad``).
    The along-track drift from the semi-major axis changing linearly during an S burn is
    included (``-3/2 n da/a`` times half the duration).
    """
    if s.t_ns != start_ns:
        s = propagate(s, start_ns)
    dur = (stop_ns - start_ns) * 1e-9
    d = burn_effect(s.a_m, s.i_rad, s.u_rad if u_start_rad is None else u_start_rad, dur, accel_m_s2, axis,
                    ex=s.ex, ey=s.ey)
    mid = replace(s, a_m=s.a_m + 0.5 * d["da_m"])
    p = propagate(mid, stop_ns)
    return MeanState(stop_ns, s.a_m + d["da_m"], p.ex + d["dex"], p.ey + d["dey"], s.i_rad + d["di_rad"],
                     (p.raan_rad + d["draan_rad"]) % TWO_PI, (p.u_rad + d["du_rad"]) % TWO_PI)
