"""Reference frames: GCRF <-> ITRF (IAU 2006/2000A, CIO based, pyerfa), WGS84 geodetic, RSW.

Earth orientation
-----------------
``GCRF -> ITRF = W(xp, yp, s') · R3(ERA) · C2I`` with ``C2I`` from ``erfa.c2i06a`` (IAU 2006
precession + IAU 2000A nutation, CIO locator s), ``ERA`` from ``erfa.era00`` (UT1), and ``W`` from
``erfa.pom00`` / ``erfa.sp00``. This equals ``erfa.c2t06a``. UT1 - UTC = 0 and zero polar motion
unless an :class:`~interfaces.astro.timescales.EarthOrientationTable` is passed (see
``timescales``).

:func:`gcrf_to_itrf_matrix` is exact (one full ``c2t06a``-equivalent per epoch, ~50 µs).
:class:`EarthOrientationNodes` is the fast path for propagation: ``C2I`` at 1-hour nodes,
interpolated, with ERA added analytically at every evaluation (interpolation error ~0.2 mm at
7000 km; freezing C2I instead would cost ~3.5 cm after 1 h).

No dependency on ``sim`` (shared by sim and ground).
"""
from __future__ import annotations

import erfa
import numpy as np

from interfaces.astro import timescales as ts

#: ERFA ellipsoid identifier for WGS84.
_WGS84 = 1


def _w_matrix(t_utc_ns, tt1, tt2, eop):
    xp, yp = ts.polar_motion_rad(t_utc_ns, eop)
    return erfa.pom00(xp, yp, erfa.sp00(tt1, tt2))


def gcrf_to_itrf_matrix(t_utc_ns, eop: ts.EarthOrientationTable | None = None) -> np.ndarray:
    """Rotation matrix ``M`` with ``r_itrf = M @ r_gcrf`` at UTC POSIX ns.

    Parameters
    ----------
    t_utc_ns : int or ndarray of int
        UTC nanoseconds since 1970 (POSIX).
    eop : EarthOrientationTable, optional
        DUT1 and polar motion; without it UT1 = UTC and no polar motion.

    Returns
    -------
    ndarray, shape (3, 3) or (n, 3, 3)
    """
    tt1, tt2 = ts.tt_jd(t_utc_ns)
    ut1, ut2 = ts.ut1_jd(t_utc_ns, eop)
    xp, yp = ts.polar_motion_rad(t_utc_ns, eop)
    return erfa.c2t06a(tt1, tt2, ut1, ut2, xp, yp)


def itrf_to_gcrf_matrix(t_utc_ns, eop: ts.EarthOrientationTable | None = None) -> np.ndarray:
    """Transpose of :func:`gcrf_to_itrf_matrix` (``r_gcrf = M @ r_itrf``)."""
    return np.swapaxes(gcrf_to_itrf_matrix(t_utc_ns, eop), -1, -2)


def itrf_to_geodetic(r_itrf_m):
    """WGS84 geodetic coordinates of ITRF position(s).

    Parameters
    ----------
    r_itrf_m : array_like, shape (3,) or (n, 3)
        Position (m).

    Returns
    -------
    lat_rad, lon_rad, alt_m : float or ndarray
        Geodetic latitude (rad), east longitude (rad, in (-pi, pi]), height above the ellipsoid (m).
    """
    elong, phi, h = erfa.gc2gd(_WGS84, np.asarray(r_itrf_m, dtype=float))
    return phi, elong, h


def geodetic_to_itrf(lat_rad, lon_rad, alt_m) -> np.ndarray:
    """ITRF position (m), shape (3,) or (n, 3), of WGS84 geodetic coordinates (rad, rad, m)."""
    return erfa.gd2gc(_WGS84, lon_rad, lat_rad, alt_m)


def rsw_matrix(r_m, v_m_s) -> np.ndarray:
    """Rotation from the state's frame to its RSW frame: rows are R, S, W unit vectors.

    R = r/|r| (radial), W = r×v/|r×v| (orbit normal), S = W×R (along-track, in the velocity
    direction for a prograde orbit). ``x_rsw = M @ x_frame``; works on (3,) or (n, 3) inputs.
    Built from components (:func:`cross_rows`, sums of squares in numpy's order): bit for bit
    ``np.stack([r/|r|, w×r̂, w])`` with ``np.cross`` and ``np.linalg.norm``, without their axis
    handling (~2x faster on the truth's 60-row batches).
    """
    r = np.asarray(r_m, dtype=float)
    v = np.asarray(v_m_s, dtype=float)
    h = cross_rows(r, v)
    m = np.empty(h.shape[:-1] + (3, 3))
    m[..., 0, :] = r / _norm_rows(r)
    m[..., 2, :] = h / _norm_rows(h)
    m[..., 1, :] = cross_rows(m[..., 2, :], m[..., 0, :])
    return m


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross(a, b)`` over the last axis of (3,) or (n, 3) arrays: numpy's own products and
    differences (x = a1 b2 - a2 b1, ...), so bit for bit, without its axis handling (~20 us a call)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _norm_rows(x: np.ndarray) -> np.ndarray:
    """``np.linalg.norm(x, axis=-1, keepdims=True)``, bit for bit (the same sum of squares in order)."""
    x0, x1, x2 = x[..., 0], x[..., 1], x[..., 2]
    return np.sqrt(x0 * x0 + x1 * x1 + x2 * x2)[..., None]


def era_rad(ut1_jd1, ut1_jd2):
    """Earth rotation angle (rad), IAU 2000 (``erfa.era00``)."""
    return erfa.era00(ut1_jd1, ut1_jd2)


class EarthOrientationNodes:
    """Celestial-to-intermediate matrices at regular TT nodes for fast GCRF->ITRF.

    The node grid is anchored at a run epoch ``epoch_utc_ns`` and spaced ``step_s`` (default
    3600 s); nodes are built lazily in blocks and kept (they are cached across propagate calls).
    Time inside a run is ``t_s`` SI seconds since the epoch, UTC treated as uniform over the run
    (no leap second inside a run).

    Arrays exposed for compiled kernels (all float64):

    - ``c2i``: (n, 9) row-major C2I matrices at nodes ``k * step_s``, k = 0..n-1
    - ``w``: (n, 9) polar-motion matrices W at the nodes (identity without EOP)
    - ``dut1``: (n,) UT1-UTC (s) at the nodes
    - ``ut1_epoch_jd1``, ``ut1_epoch_jd2_frac``: UT1 JD of the epoch ignoring DUT1 (i.e. UTC)

    The rotation at ``t_s`` is ``W(t) · R3(ERA(UT1(t))) · C2I(t)`` with C2I, W and DUT1 linearly
    interpolated between nodes and ERA evaluated analytically.
    """

    def __init__(self, epoch_utc_ns: int, step_s: float = 3600.0,
                 eop: ts.EarthOrientationTable | None = None, block: int = 48):
        self.epoch_utc_ns = int(epoch_utc_ns)
        self.step_s = float(step_s)
        self.eop = eop
        self._block = int(block)
        jd1, jd2 = ts.utc_jd(self.epoch_utc_ns)
        self.ut1_epoch_jd1 = float(jd1)
        self.ut1_epoch_jd2 = float(jd2)
        self.c2i = np.zeros((0, 9))
        self.w = np.zeros((0, 9))
        self.dut1 = np.zeros(0)

    @property
    def n_nodes(self) -> int:
        return self.dut1.shape[0]

    def ensure(self, t_end_s: float) -> bool:
        """Make sure nodes cover [0, t_end_s] (+ one node); True if arrays were extended."""
        if t_end_s < 0:
            raise ValueError("EarthOrientationNodes: times before the epoch are not supported")
        need = int(np.floor(t_end_s / self.step_s)) + 2
        if need <= self.n_nodes:
            return False
        n_new = max(need, self.n_nodes + self._block)
        k = np.arange(self.n_nodes, n_new)
        t_ns = self.epoch_utc_ns + np.round(k * self.step_s * 1e9).astype(np.int64)
        tt1, tt2 = ts.tt_jd(t_ns)
        c2i = erfa.c2i06a(tt1, tt2).reshape(-1, 9)
        w = _w_matrix(t_ns, tt1, tt2, self.eop).reshape(-1, 9)
        dut = np.broadcast_to(ts.ut1_minus_utc_s(t_ns, self.eop), k.shape).astype(float)
        self.c2i = np.concatenate([self.c2i, c2i])
        self.w = np.concatenate([self.w, w])
        self.dut1 = np.concatenate([self.dut1, dut])
        return True

    def matrix(self, t_s: float) -> np.ndarray:
        """GCRF->ITRF matrix at ``t_s`` (s since epoch) by the node scheme (Python reference)."""
        self.ensure(t_s)
        x = t_s / self.step_s
        k = min(int(np.floor(x)), self.n_nodes - 2)
        f = x - k
        c2i = ((1 - f) * self.c2i[k] + f * self.c2i[k + 1]).reshape(3, 3)
        w = ((1 - f) * self.w[k] + f * self.w[k + 1]).reshape(3, 3)
        dut = (1 - f) * self.dut1[k] + f * self.dut1[k + 1]
        era = erfa.era00(self.ut1_epoch_jd1, self.ut1_epoch_jd2 + (t_s + dut) / 86400.0)
        c, s = np.cos(era), np.sin(era)
        r3 = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        return w @ r3 @ c2i
