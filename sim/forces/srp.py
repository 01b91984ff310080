"""Solar radiation pressure, cannonball, with a shadow factor.

a = nu P_1AU (AU/|s|)^2 (Cr A / m) (-s/|s|), s = r_sun - r the spacecraft-to-Sun vector,
nu the sunlit fraction (conical shadow, :mod:`sim.environment.shadow`). P_1AU = 4.56e-6 N/m^2
by default (scenario value). Frame GCRF, SI. Source: Montenbruck & Gill (2000) eq. (3.75).
"""
from __future__ import annotations

import math

import numba as nb


@nb.njit(cache=True)
def accel_srp(r, r_sun, nu, p_1au_n_m2, au_m, cr_area_m2, mass_kg, out):
    sx = r_sun[0] - r[0]
    sy = r_sun[1] - r[1]
    sz = r_sun[2] - r[2]
    ns = math.sqrt(sx * sx + sy * sy + sz * sz)
    k = -nu * p_1au_n_m2 * (au_m / ns) ** 2 * cr_area_m2 / mass_kg / ns
    out[0] = k * sx
    out[1] = k * sy
    out[2] = k * sz
