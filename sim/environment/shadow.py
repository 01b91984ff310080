"""Conical Earth shadow (umbra + penumbra), Montenbruck & Gill (2000) Sec. 3.4.2.

Apparent radii seen from the spacecraft: Sun ``a = asin(R_sun/|s|)``, Earth ``b = asin(R_E/|r|)``,
separation ``c = acos(-r·s/(|r||s|))`` with ``s`` the spacecraft-to-Sun vector. Sunlit fraction
1 when ``c >= a + b``, 0 when ``c <= b - a`` (umbra), otherwise one minus the overlapping area of
two discs over the Sun's disc. The Earth is a sphere of radius ``R_E`` (WGS84 a by default).

The fraction is continuous but its derivative jumps at ``c = a + b`` (penumbra entry/exit) and
``c = b - a`` (umbra): the integrator must stop there (:func:`boundary_g`), otherwise SRP
errors scatter the orbit by metres with the tolerance.
"""
from __future__ import annotations

import math

import numba as nb


@nb.njit(cache=True)
def _angles(r, r_sun, r_earth_m, r_sun_m):
    sx = r_sun[0] - r[0]
    sy = r_sun[1] - r[1]
    sz = r_sun[2] - r[2]
    ns = math.sqrt(sx * sx + sy * sy + sz * sz)
    nr = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    a = math.asin(min(1.0, r_sun_m / ns))
    b = math.asin(min(1.0, r_earth_m / nr))
    cc = -(r[0] * sx + r[1] * sy + r[2] * sz) / (nr * ns)
    cc = max(-1.0, min(1.0, cc))
    c = math.acos(cc)
    return a, b, c


@nb.njit(cache=True)
def _regime_of(a, b, c):
    """0 sunlit (discs apart: c >= a + b), 2 umbra (Sun disc hidden: c <= b - a), else 1."""
    if c >= a + b:
        return 0
    if c <= b - a:
        return 2
    return 1


@nb.njit(cache=True)
def sunlit_fraction(r, r_sun, r_earth_m, r_sun_m):
    """Fraction of the Sun's disc visible from ``r`` (GCRF, m): 1 full sunlight, 0 umbra."""
    a, b, c = _angles(r, r_sun, r_earth_m, r_sun_m)
    reg = _regime_of(a, b, c)
    if reg == 0:
        return 1.0
    if reg == 2:
        return 0.0
    if c <= a - b:  # annular (Earth disc inside Sun disc: not reached in LEO)
        return 1.0 - (b * b) / (a * a)
    x = (c * c + a * a - b * b) / (2.0 * c)
    y = math.sqrt(max(0.0, a * a - x * x))
    area = (a * a * math.acos(max(-1.0, min(1.0, x / a)))
            + b * b * math.acos(max(-1.0, min(1.0, (c - x) / b))) - c * y)
    return 1.0 - area / (math.pi * a * a)


@nb.njit(cache=True)
def regime(r, r_sun, r_earth_m, r_sun_m):
    """0 sunlit, 1 penumbra, 2 umbra."""
    a, b, c = _angles(r, r_sun, r_earth_m, r_sun_m)
    return _regime_of(a, b, c)


@nb.njit(cache=True)
def boundary_g(r, r_sun, r_earth_m, r_sun_m, which):
    """Switching function (rad) of the penumbra boundary (which=0: c-(a+b)) or umbra (1: c-(b-a))."""
    a, b, c = _angles(r, r_sun, r_earth_m, r_sun_m)
    if which == 0:
        return c - (a + b)
    return c - (b - a)
