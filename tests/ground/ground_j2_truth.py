"""Small J2-only truth propagator for the ground tests (scipy DOP853, rtol 1e-12).

Independent of the project's simulator: point mass + J2 acceleration in an inertial
frame with z along the Earth's axis (Vallado eq. 8-30, J2 term of the zonal potential).
"""
import numpy as np
from scipy.integrate import solve_ivp


def j2_acceleration(r, mu, r_ref, j2):
    x, y, z = r
    rn2 = x * x + y * y + z * z
    rn = np.sqrt(rn2)
    k = -1.5 * j2 * mu * r_ref ** 2 / rn ** 5
    f = 5.0 * z * z / rn2
    return -mu * r / rn ** 3 + k * np.array([x * (1 - f), y * (1 - f), z * (3 - f)])


def _propagate(acceleration, r0, v0, t_s):
    """States (N, 3), (N, 3) at times t_s (s from the initial state) under ``acceleration(r)``."""
    def rhs(_t, y):
        return np.concatenate([y[3:], acceleration(y[:3])])
    sol = solve_ivp(rhs, (0.0, float(t_s[-1])), np.concatenate([r0, v0]), method="DOP853",
                    t_eval=t_s, rtol=1e-12, atol=1e-6)
    assert sol.success
    return sol.y[:3].T, sol.y[3:].T


def propagate_j2(r0, v0, t_s, mu, r_ref, j2):
    """States (N, 3), (N, 3) at times t_s (s from the initial state), point mass + J2."""
    return _propagate(lambda r: j2_acceleration(r, mu, r_ref, j2), r0, v0, t_s)


def zonal_acceleration(r, mu, r_ref, j):
    """Point mass + zonal harmonics J_n (dict n -> J_n), gradient of
    U = mu/r [1 - sum_n J_n (R/r)^n P_n(z/r)] (Vallado eq. 8-19, zonal terms only)."""
    from numpy.polynomial import legendre as L
    rn = np.linalg.norm(r)
    rhat = r / rn
    s = rhat[2]
    grad_s = (np.array([0.0, 0.0, 1.0]) - s * rhat) / rn
    acc = -mu * r / rn ** 3
    for n, jn in j.items():
        c = np.zeros(n + 1)
        c[n] = 1.0
        pn = L.legval(s, c)
        dpn = L.legval(s, L.legder(c))
        k = -mu * jn * r_ref ** n
        # d/dr of k r^-(n+1) P_n(s)
        acc = acc + k * (-(n + 1) * rn ** (-(n + 2)) * pn * rhat + rn ** (-(n + 1)) * dpn * grad_s)
    return acc


def propagate_zonal(r0, v0, t_s, mu, r_ref, j):
    """Like propagate_j2 with zonal harmonics J_n (dict n -> J_n)."""
    return _propagate(lambda r: zonal_acceleration(r, mu, r_ref, j), r0, v0, t_s)
