"""Point mass + J2 with the symmetry axis along GCRF z (the J2-only validation twin).

a = -mu r/|r|^3 - (3/2) J2 mu Re^2 / |r|^5 [x(1-5z²/r²), y(1-5z²/r²), z(3-5z²/r²)]
(Vallado, *Fundamentals*, 4th ed., eq. 8-30). Frame: GCRF, no Earth orientation.
Complete gravity model on its own: never add it to :mod:`sim.forces.gravity` (double counting).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True)
def accel_j2(r, mu, j2, re, out):
    x = r[0]
    y = r[1]
    z = r[2]
    r2 = x * x + y * y + z * z
    rn = math.sqrt(r2)
    k0 = -mu / (r2 * rn)
    zz = 5.0 * z * z / r2
    k2 = -1.5 * j2 * mu * re * re / (r2 * r2 * rn)
    out[0] = k0 * x + k2 * x * (1.0 - zz)
    out[1] = k0 * y + k2 * y * (1.0 - zz)
    out[2] = k0 * z + k2 * z * (3.0 - zz)


class J2Gravity:
    """Point mass + J2 (axis GCRF z) with named parameters; ``acceleration(r_gcrf_m)`` in m/s^2."""

    def __init__(self, mu_m3_s2: float, j2: float, re_m: float):
        self.mu_m3_s2 = float(mu_m3_s2)
        self.j2 = float(j2)
        self.re_m = float(re_m)

    def acceleration(self, r_gcrf_m) -> np.ndarray:
        out = np.empty(3)
        accel_j2(np.asarray(r_gcrf_m, dtype=float), self.mu_m3_s2, self.j2, self.re_m, out)
        return out
