"""Composition of force models into one compiled state-derivative kernel.

The propagator turns the scenario's ``force_model`` section into a list of model codes
(``codes``) and a packed parameter vector (``fp``, layout ``P_*`` below); :func:`derivative`
sums the models in the list. Nothing here is specific to a scenario and the integrator only
sees :func:`derivative` and the discontinuity hooks :func:`regime` / :func:`switch_g`.

State ``y`` = [r (m), v (m/s), m (kg)] in GCRF; time ``t`` in s since the run epoch.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from sim.forces._jit_cache import purge_if_sources_changed

purge_if_sources_changed()

from sim.environment.atmosphere import density_kg_m3, itrf_to_geodetic  # noqa: E402
from sim.environment.earth_orientation import gcrf_to_itrf  # noqa: E402
from sim.environment.ephemeris import body_position  # noqa: E402
from sim.environment.shadow import boundary_g, regime as shadow_regime, sunlit_fraction  # noqa: E402
from sim.forces.drag import accel_drag  # noqa: E402
from sim.forces.gravity import accel_harmonic  # noqa: E402
from sim.forces.j2 import accel_j2  # noqa: E402
from sim.forces.srp import accel_srp  # noqa: E402
from sim.forces.third_body import accel_third_body  # noqa: E402
from sim.forces.thrust import accel_thrust  # noqa: E402

# model codes
M_J2 = 1
M_HARMONIC = 2
M_DRAG = 3
M_SRP = 4
M_SUN = 5
M_MOON = 6

# fp layout
P_MU_J2, P_J2, P_RE_J2 = 0, 1, 2
P_GM, P_RADIUS, P_NMAX, P_MMAX = 3, 4, 5, 6
P_CDA, P_OMEGA_E, P_DOY0, P_SOD0, P_YEAR_DAYS, P_WGS_A, P_WGS_F = 7, 8, 9, 10, 11, 12, 13
P_CRA, P_P1AU, P_AU, P_R_EARTH_SHADOW, P_R_SUN = 14, 15, 16, 17, 18
P_MU_SUN, P_MU_MOON = 19, 20
P_THRUST_N, P_MDOT, P_AXIS, P_SIGN = 21, 22, 23, 24
P_NODE_STEP = 25
P_DAY_INDEX = 26   # UTC day of the current segment, counted from the epoch's day (0, 1, ...)
P_DIR_R, P_DIR_S, P_DIR_W = 27, 28, 29   # thrust unit vector in the spacecraft's RSW frame
P_SIZE = 30

#: Shape of :func:`derivative`'s scratch array (rows: sum, term, ITRF position, Sun, Earth
#: rotation vector, Moon; rows 6-8: the GCRF-to-ITRF matrix).
SCRATCH_SHAPE = (9, 3)


@nb.njit(cache=True, inline="always")
def _mv(m, x, out):
    for i in range(3):
        out[i] = m[i, 0] * x[0] + m[i, 1] * x[1] + m[i, 2] * x[2]


@nb.njit(cache=True, inline="always")
def _mtv_add(m, x, out):
    for i in range(3):
        out[i] += m[0, i] * x[0] + m[1, i] * x[1] + m[2, i] * x[2]


@nb.njit(cache=True, inline="always")
def _add(acc, x):
    """``acc += x`` for 3-vectors as a loop (the same sums; numba's array ``+=`` costs compile time)."""
    for i in range(3):
        acc[i] += x[i]


@nb.njit(cache=True)
def derivative(t, y, dy, codes, fp, cnm, snm, vv, ww, c2i, w, dut1, eo_s, eph, fn, buf, out, nbuf, scr):
    """dy/dt for y = [r, v, m] (GCRF, SI) with the models in ``codes`` plus thrust if fp says so.

    ``scr``: a (9, 3) float64 scratch array (:data:`SCRATCH_SHAPE`) the 3-vectors and the
    rotation matrix live in: views into it instead of seven heap arrays per call (~0.2 us of
    a ~4.6 us evaluation). Its contents on entry do not matter."""
    r = y[0:3]
    v = y[3:6]
    mass = y[6]
    acc = scr[0]
    acc[0] = 0.0
    acc[1] = 0.0
    acc[2] = 0.0
    tmp = scr[1]
    need_rot = False
    need_sun = False
    for c in codes:
        if c == M_HARMONIC or c == M_DRAG:
            need_rot = True
        if c == M_SRP or c == M_SUN:
            need_sun = True
    mrot = scr[6:9]
    if need_rot:
        gcrf_to_itrf(t, c2i, w, dut1, eo_s, mrot)
    r_itrf = scr[2]
    r_sun = scr[3]
    if need_sun:
        body_position(t, eph, fp[P_NODE_STEP], 0, r_sun)
    for c in codes:
        if c == M_J2:
            accel_j2(r, fp[P_MU_J2], fp[P_J2], fp[P_RE_J2], tmp)
            _add(acc, tmp)
        elif c == M_HARMONIC:
            _mv(mrot, r, r_itrf)
            accel_harmonic(r_itrf, fp[P_GM], fp[P_RADIUS], cnm, snm, int(fp[P_NMAX]), int(fp[P_MMAX]),
                           vv, ww, tmp)
            _mtv_add(mrot, tmp, acc)
        elif c == M_DRAG:
            _mv(mrot, r, r_itrf)
            lat, lon, h = itrf_to_geodetic(r_itrf[0], r_itrf[1], r_itrf[2], fp[P_WGS_A], fp[P_WGS_F])
            # NRLMSISE-00 takes an integer day of year: the density jumps (~1 %) at UTC midnight,
            # so the propagator integrates day by day with the day fixed per segment (P_DAY_INDEX)
            dd = fp[P_DAY_INDEX]
            doy = fp[P_DOY0] + dd
            while doy > fp[P_YEAR_DAYS]:
                doy -= fp[P_YEAR_DAYS]
            rho = density_kg_m3(fn, buf, out, nbuf, doy, fp[P_SOD0] + t - dd * 86400.0, lat, lon, h)
            om = scr[4]
            for i in range(3):
                om[i] = fp[P_OMEGA_E] * mrot[2, i]
            accel_drag(r, v, rho, fp[P_CDA], mass, om, tmp)
            _add(acc, tmp)
        elif c == M_SRP:
            nu = sunlit_fraction(r, r_sun, fp[P_R_EARTH_SHADOW], fp[P_R_SUN])
            if nu > 0.0:
                accel_srp(r, r_sun, nu, fp[P_P1AU], fp[P_AU], fp[P_CRA], mass, tmp)
                _add(acc, tmp)
        elif c == M_SUN:
            accel_third_body(r, r_sun, fp[P_MU_SUN], acc)
        elif c == M_MOON:
            r_moon = scr[5]
            body_position(t, eph, fp[P_NODE_STEP], 6, r_moon)
            accel_third_body(r, r_moon, fp[P_MU_MOON], acc)
    dmdt = 0.0
    if fp[P_THRUST_N] > 0.0:
        accel_thrust(r, v, mass, fp[P_DIR_R], fp[P_DIR_S], fp[P_DIR_W], fp[P_THRUST_N], tmp)
        _add(acc, tmp)
        dmdt = -fp[P_MDOT]
    dy[0] = y[3]
    dy[1] = y[4]
    dy[2] = y[5]
    dy[3] = acc[0]
    dy[4] = acc[1]
    dy[5] = acc[2]
    dy[6] = dmdt


@nb.njit(cache=True)
def has_switches(codes):
    """True when a model has derivative discontinuities in time (SRP shadow boundaries)."""
    for c in codes:
        if c == M_SRP:
            return True
    return False


@nb.njit(cache=True)
def regime(t, y, codes, fp, eph):
    """Discrete regime of the discontinuous models: shadow 0 sunlit, 1 penumbra, 2 umbra."""
    r_sun = np.empty(3)
    body_position(t, eph, fp[P_NODE_STEP], 0, r_sun)
    return shadow_regime(y[0:3], r_sun, fp[P_R_EARTH_SHADOW], fp[P_R_SUN])


@nb.njit(cache=True)
def switch_g(t, y, fp, eph, which):
    """Continuous switching function whose zero is a regime boundary (see shadow.boundary_g)."""
    r_sun = np.empty(3)
    body_position(t, eph, fp[P_NODE_STEP], 0, r_sun)
    return boundary_g(y[0:3], r_sun, fp[P_R_EARTH_SHADOW], fp[P_R_SUN], which)
