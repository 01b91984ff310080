"""Analytic Sun and Moon geocentric positions (GCRF), tabulated at nodes and Hermite-interpolated.

Sources (pyerfa):

- Sun: ``-erfa.epv00`` (Earth heliocentric position/velocity, BCRS ~ GCRF axes; VSOP2000-fit,
  errors of a few km, i.e. < 0.01 arcsec in direction). Geometric, no light time, no aberration.
- Moon: ``erfa.moon98`` (Meeus, GCRS): RMS 2.9 arcsec / 6.1 km, worst 18 arcsec / 32 km vs
  ELP/MPP02 (1950-2100). At LEO a 32 km Moon error changes the lunar tidal acceleration by
  ~1e-4 relative (~1e-10 m/s^2).

Both are evaluated in TT at nodes ``k * step_s`` after the epoch (default 1 h) and interpolated
with cubic Hermite polynomials using the analytic velocities (interpolation error ~1 cm for the
Moon, far below the series' own error).

Table layout ``eph`` (n, 12): Sun r (m), Sun v (m/s), Moon r (m), Moon v (m/s).
"""
from __future__ import annotations

import erfa
import numba as nb
import numpy as np

from interfaces.astro import timescales as ts
from interfaces.astro.constants import AU_M, DAY_S
from sim.environment.earth_orientation import node_interval


def sun_moon_nodes(epoch_utc_ns: int, k_start: int, k_end: int, step_s: float) -> np.ndarray:
    """Table rows for nodes k_start..k_end-1 (see module doc)."""
    k = np.arange(k_start, k_end)
    t_ns = int(epoch_utc_ns) + np.round(k * step_s * 1e9).astype(np.int64)
    tt1, tt2 = ts.tt_jd(t_ns)
    pvh, _ = erfa.epv00(tt1, tt2)
    pvm = erfa.moon98(tt1, tt2)
    out = np.empty((k.size, 12))
    out[:, 0:3] = -pvh["p"] * AU_M
    out[:, 3:6] = -pvh["v"] * AU_M / DAY_S
    out[:, 6:9] = pvm["p"] * AU_M
    out[:, 9:12] = pvm["v"] * AU_M / DAY_S
    return out


@nb.njit(cache=True)
def body_position(t_s, eph, step_s, col, out):
    """Hermite-interpolated position (m) of the body at column ``col`` (0 Sun, 6 Moon) into out."""
    k, u = node_interval(t_s, step_s, eph.shape[0])
    u2 = u * u
    u3 = u2 * u
    h00 = 2.0 * u3 - 3.0 * u2 + 1.0
    h10 = u3 - 2.0 * u2 + u
    h01 = -2.0 * u3 + 3.0 * u2
    h11 = u3 - u2
    for i in range(3):
        out[i] = (h00 * eph[k, col + i] + h10 * step_s * eph[k, col + 3 + i]
                  + h01 * eph[k + 1, col + i] + h11 * step_s * eph[k + 1, col + 3 + i])
