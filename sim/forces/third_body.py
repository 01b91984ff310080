"""Third-body point-mass gravity (Sun, Moon) on a geocentric orbit.

a = mu_b ( (r_b - r)/|r_b - r|^3 - r_b/|r_b|^3 )  (direct minus indirect term),
Montenbruck & Gill (2000) eq. (3.37). Frame GCRF, SI.
"""
from __future__ import annotations


import numba as nb


@nb.njit(cache=True)
def accel_third_body(r, r_b, mu_b, out):
    dx = r_b[0] - r[0]
    dy = r_b[1] - r[1]
    dz = r_b[2] - r[2]
    d3 = (dx * dx + dy * dy + dz * dz) ** 1.5
    b3 = (r_b[0] * r_b[0] + r_b[1] * r_b[1] + r_b[2] * r_b[2]) ** 1.5
    out[0] += mu_b * (dx / d3 - r_b[0] / b3)
    out[1] += mu_b * (dy / d3 - r_b[1] / b3)
    out[2] += mu_b * (dz / d3 - r_b[2] / b3)
