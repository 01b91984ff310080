"""Inclination correction block (i_cor): cross-track firings at the nodes.

Paper (AAS 23-296, "Maneuver Blocks" 3): positive/negative cross-track firings after the
ascending node raise/lower the inclination. Generalised to the relative i-vector
``(Delta i, sin i Delta Omega)``: a +W firing centred on argument of latitude u moves it by
``(f T / v) sinc(nT/2) (cos u, sin u)`` (Gauss: di/dt = cos u f/v, dOmega/dt = sin u f/(v sin i)),
so a firing at the node (u = 0, +W; or u = 180 deg, -W) changes only Delta i, and a small
shift of the firing point also nulls a residual Delta Omega at almost no extra cost.
"""
from __future__ import annotations

import math

from flight.blocks.common import BurnIntent, sinc_arc
from flight.orbit import TWO_PI
from flight.targets import Desired, Relative


def i_vector_error(rel: Relative, desired: Desired, fix_raan: bool = True) -> tuple[float, float]:
    """Needed change of the relative i-vector (rad): desired minus current."""
    dix, diy = desired.i_vector(rel.i_rad)
    cur_y = math.sin(rel.i_rad) * rel.draan_rad
    return dix - rel.di_rad, (diy - cur_y) if fix_raan else 0.0


def step(rel: Relative, desired: Desired, accel_m_s2: float, n_rad_s: float, max_s: float, min_s: float,
         fix_raan: bool = True, prefer_descending: bool = False, tol_rad: float = 0.0) -> BurnIntent | None:
    """One cross-track firing toward the desired i-vector.

    None inside the deadband ``|error| <= tol_rad`` or if the firing would be shorter than ``min_s``.
    """
    return toward(rel, i_vector_error(rel, desired, fix_raan), accel_m_s2, n_rad_s, max_s, min_s,
                  prefer_descending, tol_rad)


def toward(rel: Relative, need: tuple[float, float], accel_m_s2: float, n_rad_s: float, max_s: float, min_s: float,
           prefer_descending: bool = False, tol_rad: float = 0.0, block: str = "i_cor") -> BurnIntent | None:
    """One cross-track firing changing the relative i-vector by ``need`` (rad), at most ``max_s``.

    None inside the deadband ``|need| <= tol_rad`` or if the firing would be shorter than ``min_s``.
    """
    nx, ny = need
    mag = math.hypot(nx, ny)
    if mag <= tol_rad:
        return None
    v = n_rad_s * rel.a_m
    t = mag * v / accel_m_s2
    for _ in range(5):
        t = min(max_s, mag * v / (accel_m_s2 * sinc_arc(n_rad_s, t)))
    dur = int(round(t))
    if dur < min_s:
        return None
    phase = math.atan2(ny, nx)
    sign = -1 if prefer_descending else 1
    u_c = (phase if sign > 0 else phase + math.pi) % TWO_PI
    return BurnIntent(block, "W", sign, dur, u_c, None,
                      f"i-vector error ({math.degrees(nx):+.5f}, {math.degrees(ny):+.5f}) deg")
