"""INTERIM two-body + J2 propagator with the Propagator API (backbone bring-up only).

Replaced by sim/dynamics/propagator.py (full force model); delete once that lands.
"""
from __future__ import annotations

import dataclasses

import numpy as np
from scipy.integrate import solve_ivp

from interfaces.astro.constants import G0_M_S2, J2_EGM96, MU_EARTH_M3_S2, R_EARTH_EGM96_M


@dataclasses.dataclass(frozen=True)
class SpacecraftPhysical:
    mass_kg: float
    drag_area_m2: float
    cd: float
    srp_area_m2: float
    cr: float


@dataclasses.dataclass(frozen=True)
class ThrustSpec:
    axis: int
    sign: int
    thrust_n: float
    isp_s: float


class Propagator:
    def __init__(self, force_model, integrator, epoch_utc_ns, physical):
        self.rtol = 1e-10

    def _rhs(self, t, y, thrust):
        r = y[:3]
        rn = np.linalg.norm(r)
        z2 = (r[2] / rn) ** 2
        k = 1.5 * J2_EGM96 * MU_EARTH_M3_S2 * R_EARTH_EGM96_M**2 / rn**5
        a = -MU_EARTH_M3_S2 * r / rn**3 + k * r * np.array([5 * z2 - 1, 5 * z2 - 1, 5 * z2 - 3])
        dm = 0.0
        if thrust is not None:
            v = y[3:6]
            rh = r / rn
            w = np.cross(r, v)
            w /= np.linalg.norm(w)
            s = np.cross(w, rh)
            a = a + thrust.sign * thrust.thrust_n / y[6] * (rh, s, w)[thrust.axis]
            dm = -thrust.thrust_n / (thrust.isp_s * G0_M_S2)
        return np.concatenate([y[3:6], a, [dm]])

    def propagate(self, t0_s, y0, t1_s, sample_times_s=None, thrust=None):
        sol = solve_ivp(self._rhs, (t0_s, t1_s), y0, method="DOP853", rtol=self.rtol, atol=1e-6,
                        dense_output=sample_times_s is not None, args=(thrust,))
        ys = sol.sol(sample_times_s).T if sample_times_s is not None else np.zeros((0, 7))
        return sol.y[:, -1].copy(), ys

    def illumination(self, t_s, r_gcrf_m):
        return 1.0, np.array([1.0, 0.0, 0.0])
