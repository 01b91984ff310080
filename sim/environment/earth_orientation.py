"""GCRF -> ITRF rotation for compiled kernels, from 1-hour IAU 2006/2000A nodes.

The node tables come from :class:`interfaces.astro.frames.EarthOrientationNodes` (C2I by
``erfa.c2i06a``, polar motion W, UT1-UTC). Here ``C2I`` and ``W`` are interpolated linearly
between nodes and the Earth rotation angle (IAU 2000, ``erfa.era00`` formula) is evaluated
analytically at each call: ``M = W · R3(ERA) · C2I`` (error vs ``erfa.c2t06a`` ~0.1 mm at 7000 km).

Scalars ``eo_s`` = [node step (s), UT1 JD part 1 - 2451545.0 of the epoch, UT1 JD part 2 of
the epoch] (UT1 = UTC at the epoch; DUT1 comes from the node table).
"""
from __future__ import annotations

import numba as nb
import numpy as np

TWO_PI = 2.0 * np.pi


@nb.njit(cache=True)
def node_interval(t_s, step_s, n_nodes):
    """Node table interval of ``t_s`` (nodes every ``step_s`` from 0): ``(k, f)`` with
    ``t_s = (k + f) step_s`` and ``0 <= k <= n_nodes - 2`` (``f`` outside [0, 1) past the ends:
    linear extrapolation from the first or last interval)."""
    x = t_s / step_s
    k = int(np.floor(x))
    if k > n_nodes - 2:
        k = n_nodes - 2
    if k < 0:
        k = 0
    return k, x - k


@nb.njit(cache=True, fastmath=False)
def era_rad(d1, d2):
    """Earth rotation angle (rad) for UT1 JD = 2451545.0 + d1 + d2 (IAU 2000, as erfa.era00)."""
    f = (d1 % 1.0) + (d2 % 1.0)
    theta = TWO_PI * (f + 0.7790572732640 + 0.00273781191135448 * (d1 + d2))
    theta = theta % TWO_PI
    if theta < 0.0:
        theta += TWO_PI
    return theta


@nb.njit(cache=True)
def gcrf_to_itrf(t_s, c2i, w, dut1, eo_s, m_out):
    """Fill ``m_out`` (3, 3) with the GCRF->ITRF matrix at ``t_s`` seconds since the epoch."""
    k, f = node_interval(t_s, eo_s[0], dut1.shape[0])
    g = 1.0 - f
    dut = g * dut1[k] + f * dut1[k + 1]
    era = era_rad(eo_s[1], eo_s[2] + (t_s + dut) / 86400.0)
    ce = np.cos(era)
    se = np.sin(era)
    # column j of R3(era) @ C2I (t0, t1, t2), then W @ it; the same sums as with the whole
    # product in a (3, 3) scratch array, without allocating one per force evaluation
    for j in range(3):
        a0 = g * c2i[k, j] + f * c2i[k + 1, j]
        a1 = g * c2i[k, 3 + j] + f * c2i[k + 1, 3 + j]
        a2 = g * c2i[k, 6 + j] + f * c2i[k + 1, 6 + j]
        t0 = ce * a0 + se * a1
        t1 = -se * a0 + ce * a1
        t2 = a2
        for i in range(3):
            s = 0.0
            s += (g * w[k, 3 * i] + f * w[k + 1, 3 * i]) * t0
            s += (g * w[k, 3 * i + 1] + f * w[k + 1, 3 * i + 1]) * t1
            s += (g * w[k, 3 * i + 2] + f * w[k + 1, 3 * i + 2]) * t2
            m_out[i, j] = s
