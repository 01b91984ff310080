"""Atmospheric drag, cannonball, atmosphere co-rotating with the Earth.

a = -1/2 rho (Cd A / m) |v_rel| v_rel, v_rel = v - omega_E k_itrf × r (GCRF), with k_itrf the
ITRF z axis expressed in GCRF and omega_E = 7.292115146706979e-5 rad/s (no winds).
Density from NRLMSISE-00 (:mod:`sim.environment.atmosphere`) at the WGS84 geodetic position.
Units SI. Source: Montenbruck & Gill (2000) eq. (3.97)-(3.98).
"""
from __future__ import annotations

import math

import numba as nb


@nb.njit(cache=True)
def accel_drag(r, v, rho, cd_area_m2, mass_kg, omega_vec, out):
    """Drag acceleration (m/s^2, GCRF); ``omega_vec`` Earth rotation vector in GCRF (rad/s)."""
    vr0 = v[0] - (omega_vec[1] * r[2] - omega_vec[2] * r[1])
    vr1 = v[1] - (omega_vec[2] * r[0] - omega_vec[0] * r[2])
    vr2 = v[2] - (omega_vec[0] * r[1] - omega_vec[1] * r[0])
    vn = math.sqrt(vr0 * vr0 + vr1 * vr1 + vr2 * vr2)
    k = -0.5 * rho * cd_area_m2 / mass_kg * vn
    out[0] = k * vr0
    out[1] = k * vr1
    out[2] = k * vr2
