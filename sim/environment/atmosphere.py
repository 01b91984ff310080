"""NRLMSISE-00 total mass density through pymsis' Fortran core, callable from numba.

pymsis' ``calculate`` costs ~28 µs per call; the integrator needs the density at every stage
(no coarse interpolation: a 1e-5 density error is ~2 m along-track per week). So the f2py
routine ``msis00f.pymsiscalc`` is called directly through its C pointer (a ctypes function
passed into the compiled kernel): ~2 µs per call, identical numbers to ``pymsis.calculate``
with ``version=0``.

Switches (NRLMSISE-00 legacy array of 25): all 1 except switch 9 which follows ``ap_mode``:

- ``three_hourly``: switch 9 = -1, the 7-element ap array with all values = Ap (the reference
  code's setting, and satkit's);
- ``daily``: switch 9 = 1, daily Ap only (~1.4 % lower density at 550 km).

The switches are Fortran global state shared with any other pymsis user in the process, so
:meth:`Nrlmsise00.activate` re-selects them (under pymsis' own lock) before every
integration, and the integration holds that lock. Inputs are geodetic WGS84 (deg, deg, km);
the core is float32 (density noise ~1e-7 relative).
"""
from __future__ import annotations

import ctypes
import math

import numba as nb
import numpy as np
from pymsis import msis as _msis
from pymsis import msis00f as _msis00f

AP_MODES = {"three_hourly": -1, "daily": 1}

_PROTO = ctypes.CFUNCTYPE(None, *([ctypes.c_void_p] * 10))


def _capsule_address(capsule) -> int:
    get_name = ctypes.pythonapi.PyCapsule_GetName
    get_name.restype = ctypes.c_char_p
    get_name.argtypes = [ctypes.py_object]
    get_ptr = ctypes.pythonapi.PyCapsule_GetPointer
    get_ptr.restype = ctypes.c_void_p
    get_ptr.argtypes = [ctypes.py_object, ctypes.c_char_p]
    return int(get_ptr(capsule, get_name(capsule)))


class Nrlmsise00:
    """NRLMSISE-00 with constant space weather.

    Parameters
    ----------
    f107_sfu, f107a_sfu : float
        Daily (previous day) and 81-day mean F10.7 (sfu).
    ap : float
        Daily Ap; in ``three_hourly`` mode all seven ap values.
    ap_mode : str
        ``"three_hourly"`` (switch 9 = -1) or ``"daily"`` (switch 9 = 1).
    """

    def __init__(self, f107_sfu: float, f107a_sfu: float, ap: float, ap_mode: str):
        if ap_mode not in AP_MODES:
            raise ValueError(f"force_model.drag.ap_mode: {ap_mode!r} is not one of {sorted(AP_MODES)}")
        self.ap_mode = ap_mode
        self.options = _msis.create_options(geomagnetic_activity=AP_MODES[ap_mode])
        self.fn = _PROTO(_capsule_address(_msis00f.pymsiscalc._cpointer))
        # buffer: day, utsec, lon, lat, alt, f107, f107a, ap[7]
        self.buf = np.zeros(14, dtype=np.float32)
        self.buf[5] = f107_sfu
        self.buf[6] = f107a_sfu
        self.buf[7:14] = ap
        self.out = np.zeros(11, dtype=np.float32)
        self.n = np.ones(1, dtype=np.int32)

    @property
    def lock(self):
        """pymsis' module lock (the Fortran state is process-global)."""
        return _msis._lock

    def activate(self) -> None:
        """Select this model's switches in the Fortran core (call with :attr:`lock` held)."""
        if _msis00f._last_used_options != self.options:
            _msis00f.pyinitswitch(self.options, parmpath=_msis._MSIS_PARAMETER_PATH)
            _msis00f._last_used_options = self.options


@nb.njit(cache=True)
def itrf_to_geodetic(x, y, z, a_m, f):
    """WGS84 geodetic (lat rad, lon rad, h m) of an ITRF position (m), in closed form.

    Heikkinen (1982), "Geschlossene Formeln zur Berechnung räumlicher geodätischer Koordinaten
    aus rechtwinkligen Koordinaten", Z. Vermess. 107 (as written out in Zhu, IEEE Trans. AES 30,
    1994): one cube root and a few square roots, no iteration. From the surface to 1,600 km it
    agrees with ERFA's ``gc2gd`` (Fukushima's method) to ~4e-9 m in height and ~2e-12 rad
    (10 um) in latitude (tests/sim/test_atmosphere.py), ~0.16 us a call in numba against
    0.41 us for the six-step fixed-point iteration it replaces (whose height was good to
    ~1e-7 m). Valid everywhere but within ~20 km of the Earth's centre (where ``g`` below is
    not positive).
    """
    e2 = f * (2.0 - f)
    b = a_m * (1.0 - f)
    ep2 = e2 / (1.0 - e2)
    p2 = x * x + y * y
    p = math.sqrt(p2)
    z2 = z * z
    ff = 54.0 * b * b * z2
    g = p2 + (1.0 - e2) * z2 - e2 * (a_m * a_m - b * b)
    c = e2 * e2 * ff * p2 / (g * g * g)
    s = np.cbrt(1.0 + c + math.sqrt(c * c + 2.0 * c))
    k = s + 1.0 + 1.0 / s
    pp = ff / (3.0 * k * k * g * g)
    q = math.sqrt(1.0 + 2.0 * e2 * e2 * pp)
    r0 = (-pp * e2 * p / (1.0 + q)
          + math.sqrt(0.5 * a_m * a_m * (1.0 + 1.0 / q) - pp * (1.0 - e2) * z2 / (q * (1.0 + q)) - 0.5 * pp * p2))
    t = p - e2 * r0
    u = math.sqrt(t * t + z2)
    v = math.sqrt(t * t + (1.0 - e2) * z2)
    z0 = b * b * z / (a_m * v)
    h = u * (1.0 - b * b / (a_m * v))
    return math.atan2(z + ep2 * z0, p), math.atan2(y, x), h


@nb.njit(cache=True)
def density_kg_m3(fn, buf, out, nbuf, doy, utsec, lat_rad, lon_rad, alt_m):
    """Total mass density (kg/m^3) from the NRLMSISE-00 Fortran core (pymsis output column 0)."""
    buf[0] = doy
    buf[1] = utsec
    buf[2] = lon_rad * 57.29577951308232
    buf[3] = lat_rad * 57.29577951308232
    buf[4] = alt_m * 1e-3
    # addresses of buf[0] .. buf[7] (float32: 4 bytes apart), without an array view for each
    b = buf.ctypes.data
    fn(b, b + 4, b + 8, b + 12, b + 16, b + 20, b + 24, b + 28, out.ctypes.data, nbuf.ctypes.data)
    return float(out[0])
