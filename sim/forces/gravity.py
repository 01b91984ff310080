"""Earth gravity field: spherical harmonics (EGM96) by the Montenbruck–Gill V/W recursion.

Formula: Montenbruck & Gill, *Satellite Orbits* (2000), Sec. 3.2.4-3.2.5, eqs. (3.28)-(3.33):
the acceleration is evaluated in the Earth-fixed (ITRF) frame from un-normalised C_nm, S_nm
(converted once from the fully normalised file values) and includes the central term
(C00 = 1). Units: m, m/s^2. Frame: ITRF in and out (the caller rotates).

Do not combine with :mod:`sim.forces.j2` (that is a separate, complete point-mass + J2 model).
"""
from __future__ import annotations

import math
from importlib import resources

import numba as nb
import numpy as np

_DEFAULT_FILE = "egm96_deg36.gfc"


def load_gfc(path=None, max_degree: int = 36):
    """Read an ICGEM .gfc file: (gm, radius, cbar, sbar) with arrays (N+1, N+1), normalised."""
    if path is None:
        text = resources.files("sim").joinpath("data", _DEFAULT_FILE).read_text(encoding="ascii")
    else:
        with open(path, "r", encoding="ascii") as fh:
            text = fh.read()
    gm = radius = None
    cbar = np.zeros((max_degree + 1, max_degree + 1))
    sbar = np.zeros((max_degree + 1, max_degree + 1))
    in_head = True
    top = -1
    for line in text.splitlines():
        parts = line.split()
        if not parts:
            continue
        if in_head:
            if parts[0] == "earth_gravity_constant":
                gm = float(parts[1])
            elif parts[0] == "radius":
                radius = float(parts[1])
            elif parts[0] == "end_of_head":
                in_head = False
            continue
        if parts[0] != "gfc":
            continue
        n, m = int(parts[1]), int(parts[2])
        if n <= max_degree and m <= max_degree:
            cbar[n, m] = float(parts[3].replace("D", "E"))
            sbar[n, m] = float(parts[4].replace("D", "E"))
            top = max(top, n)
    if gm is None or radius is None or top < max_degree:
        raise ValueError(f"gravity file lacks GM/radius or degree {max_degree} (has {top})")
    return gm, radius, cbar, sbar


def unnormalise(cbar: np.ndarray, sbar: np.ndarray):
    """Fully normalised -> un-normalised: C_nm = N_nm Cbar_nm, N_nm = sqrt((2-δ_m0)(2n+1)(n-m)!/(n+m)!)."""
    n_max = cbar.shape[0] - 1
    c = np.zeros_like(cbar)
    s = np.zeros_like(sbar)
    for n in range(n_max + 1):
        for m in range(n + 1):
            lf = math.lgamma(n - m + 1) - math.lgamma(n + m + 1)
            nn = math.sqrt((1.0 if m == 0 else 2.0) * (2 * n + 1) * math.exp(lf))
            c[n, m] = cbar[n, m] * nn
            s[n, m] = sbar[n, m] * nn
    return c, s


@nb.njit(cache=True, error_model="numpy")
def accel_harmonic(r_itrf, gm, radius, cnm, snm, n_max, m_max, vv, ww, out):
    """Acceleration (m/s^2, ITRF) of the field truncated at degree n_max, order m_max.

    ``cnm``, ``snm`` un-normalised; ``vv``, ``ww`` scratch arrays of at least (n_max+2, n_max+2).
    """
    x = r_itrf[0]
    y = r_itrf[1]
    z = r_itrf[2]
    r2 = x * x + y * y + z * z
    rho = radius * radius / r2
    x0 = radius * x / r2
    y0 = radius * y / r2
    z0 = radius * z / r2
    vv[0, 0] = radius / math.sqrt(r2)
    ww[0, 0] = 0.0
    vv[1, 0] = z0 * vv[0, 0]
    ww[1, 0] = 0.0
    m_top = m_max + 1
    # sectorial V_mm, W_mm (one chain over m) and the terms just below them
    for m in range(1, m_top + 1):
        vv[m, m] = (2 * m - 1) * (x0 * vv[m - 1, m - 1] - y0 * ww[m - 1, m - 1])
        ww[m, m] = (2 * m - 1) * (x0 * ww[m - 1, m - 1] + y0 * vv[m - 1, m - 1])
        if m <= n_max:
            vv[m + 1, m] = (2 * m + 1) * z0 * vv[m, m]
            ww[m + 1, m] = (2 * m + 1) * z0 * ww[m, m]
    # then degree by degree: the orders of one degree do not depend on each other, so the
    # processor overlaps them (order by order, each term waited for the one before: ~35 %
    # slower); every term is the same expression as before, so the same bits
    for n in range(2, n_max + 2):
        vv[n, 0] = ((2 * n - 1) * z0 * vv[n - 1, 0] - (n - 1) * rho * vv[n - 2, 0]) / n
        ww[n, 0] = 0.0
        for m in range(1, min(n - 2, m_top) + 1):
            vv[n, m] = ((2 * n - 1) * z0 * vv[n - 1, m] - (n + m - 1) * rho * vv[n - 2, m]) / (n - m)
            ww[n, m] = ((2 * n - 1) * z0 * ww[n - 1, m] - (n + m - 1) * rho * ww[n - 2, m]) / (n - m)
    ax = 0.0
    ay = 0.0
    az = 0.0
    for m in range(0, m_max + 1):
        for n in range(m, n_max + 1):
            if m == 0:
                c = cnm[n, 0]
                ax -= c * vv[n + 1, 1]
                ay -= c * ww[n + 1, 1]
                az -= (n + 1) * c * vv[n + 1, 0]
            else:
                c = cnm[n, m]
                s = snm[n, m]
                fac = 0.5 * (n - m + 1) * (n - m + 2)
                ax += 0.5 * (-c * vv[n + 1, m + 1] - s * ww[n + 1, m + 1]) \
                    + fac * (c * vv[n + 1, m - 1] + s * ww[n + 1, m - 1])
                ay += 0.5 * (-c * ww[n + 1, m + 1] + s * vv[n + 1, m + 1]) \
                    + fac * (-c * ww[n + 1, m - 1] + s * vv[n + 1, m - 1])
                az += (n - m + 1) * (-c * vv[n + 1, m] - s * ww[n + 1, m])
    k = gm / (radius * radius)
    out[0] = k * ax
    out[1] = k * ay
    out[2] = k * az


class GravityField:
    """Spherical-harmonic field (EGM96 shipped file by default), degree ``degree``, order ``order``.

    ``acceleration(r_itrf_m)`` returns m/s^2 in ITRF (includes the central term).
    """

    def __init__(self, degree: int, order: int, path=None):
        if not (2 <= degree <= 36):
            raise ValueError(f"force_model.gravity.degree: {degree} not in 2..36 (shipped file)")
        if not (0 <= order <= degree):
            raise ValueError(f"force_model.gravity.order: {order} not in 0..degree")
        self.degree = int(degree)
        self.order = int(order)
        self.gm_m3_s2, self.radius_m, cbar, sbar = load_gfc(path, 36)
        c, s = unnormalise(cbar[: degree + 1, : degree + 1], sbar[: degree + 1, : degree + 1])
        self.cnm = np.ascontiguousarray(c)
        self.snm = np.ascontiguousarray(s)

    def scratch(self):
        n = self.degree + 3
        return np.zeros((n, n)), np.zeros((n, n))

    def acceleration(self, r_itrf_m) -> np.ndarray:
        vv, ww = self.scratch()
        out = np.empty(3)
        accel_harmonic(np.asarray(r_itrf_m, dtype=float), self.gm_m3_s2, self.radius_m, self.cnm,
                       self.snm, self.degree, self.order, vv, ww, out)
        return out
