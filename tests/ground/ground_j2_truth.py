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


def propagate_j2(r0, v0, t_s, mu, r_ref, j2):
    """States (N, 3), (N, 3) at times t_s (s from the initial state)."""
    def rhs(_t, y):
        return np.concatenate([y[3:], j2_acceleration(y[:3], mu, r_ref, j2)])
    sol = solve_ivp(rhs, (0.0, float(t_s[-1])), np.concatenate([r0, v0]), method="DOP853",
                    t_eval=t_s, rtol=1e-12, atol=1e-6)
    assert sol.success
    return sol.y[:3].T, sol.y[3:].T
