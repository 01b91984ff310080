"""Time scales: UTC nanoseconds (POSIX) -> UTC / TAI / TT / UT1 two-part Julian dates, via pyerfa.

Conventions
-----------
- ``t_utc_ns`` is an integer count of nanoseconds since 1970-01-01T00:00:00 UTC in the POSIX
  sense (every day has 86 400 s; a leap second is not representable). It is split into whole
  days and a day fraction before conversion, so nanosecond resolution survives.
- UTC two-part JD follows the ERFA "quasi-JD" convention (``erfa.utctai`` handles leap seconds;
  the table is built into ERFA, no file needed).
- UT1: ``UT1 - UTC = 0`` and no polar motion unless an :class:`EarthOrientationTable` is
  passed. With zero DUT1 the Earth-fixed frame is off by up to 0.9 s of Earth rotation
  (~400 m at the equator): fine for ground geometry at the 1e-4 rad level, and it is the
  documented truth-simulator convention for validation against tools run with the same setting.
  Pass a table (e.g. from IERS ``finals2000A.all``) for real Earth orientation.

No dependency on ``sim`` (this module is shared by sim and ground).
"""
from __future__ import annotations

from dataclasses import dataclass

import erfa
import numpy as np

from interfaces.timeutil import NS_PER_DAY, iso_to_ns

#: JD of the POSIX epoch 1970-01-01T00:00:00 (UTC).
JD_POSIX_EPOCH = 2440587.5
#: JD of J2000.0 (TT).
JD_J2000 = 2451545.0
#: MJD zero point.
MJD_ZERO = 2400000.5
#: Arcseconds to radians.
ARCSEC_RAD = np.pi / (180.0 * 3600.0)



@dataclass(frozen=True)
class EarthOrientationTable:
    """Tabulated Earth-orientation parameters, linearly interpolated in UTC MJD.

    Parameters
    ----------
    mjd_utc : ndarray, shape (n,)
        UTC modified Julian dates of the rows (day), increasing.
    ut1_minus_utc_s : ndarray, shape (n,)
        UT1 - UTC (s).
    xp_rad, yp_rad : ndarray, shape (n,)
        Polar-motion coordinates of the CIP (rad).
    """

    mjd_utc: np.ndarray
    ut1_minus_utc_s: np.ndarray
    xp_rad: np.ndarray
    yp_rad: np.ndarray

    def at(self, mjd_utc):
        """Interpolated ``(ut1_minus_utc_s, xp_rad, yp_rad)`` at UTC MJD (scalar or array).

        Linear interpolation between rows; across a leap second the DUT1 jump is kept by
        removing it before interpolation (ERFA convention for UT1-UTC tables).
        """
        m = np.asarray(mjd_utc, dtype=float)
        if np.any(m < self.mjd_utc[0]) or np.any(m > self.mjd_utc[-1]):
            raise ValueError("EarthOrientationTable: date outside the table")
        dut = np.interp(m, self.mjd_utc, np.unwrap(self.ut1_minus_utc_s, period=1.0))
        # np.unwrap with period 1 s removes leap-second jumps; restore the branch of the row below
        idx = np.clip(np.searchsorted(self.mjd_utc, m, side="right") - 1, 0, len(self.mjd_utc) - 1)
        jump = self.ut1_minus_utc_s[idx] - np.unwrap(self.ut1_minus_utc_s, period=1.0)[idx]
        return (dut + jump,
                np.interp(m, self.mjd_utc, self.xp_rad),
                np.interp(m, self.mjd_utc, self.yp_rad))

    @classmethod
    def from_finals2000a(cls, path) -> "EarthOrientationTable":
        """Parse an IERS ``finals2000A.all`` file (fixed columns; IERS Bulletin A values).

        Rows without UT1-UTC are dropped. Column positions per the IERS readme
        (MJD 8-15, PM-x 19-27 arcsec, PM-y 38-46 arcsec, UT1-UTC 59-68 s; 1-based).
        """
        mjd, dut, xp, yp = [], [], [], []
        with open(path, "r", encoding="ascii", errors="replace") as fh:
            for line in fh:
                try:
                    m = float(line[7:15])
                    x = float(line[18:27])
                    y = float(line[37:46])
                    d = float(line[58:68])
                except ValueError:
                    continue
                mjd.append(m)
                xp.append(x * ARCSEC_RAD)
                yp.append(y * ARCSEC_RAD)
                dut.append(d)
        if not mjd:
            raise ValueError(f"no Earth-orientation rows in {path}")
        return cls(np.array(mjd), np.array(dut), np.array(xp), np.array(yp))


def utc_jd(t_utc_ns):
    """UTC two-part quasi-JD ``(jd1, jd2)`` from POSIX nanoseconds (scalar or integer array).

    ``jd1`` is the JD of the preceding midnight (x.5), ``jd2`` the day fraction.
    """
    t = np.asarray(t_utc_ns, dtype=np.int64)
    days, rem_ns = np.divmod(t, NS_PER_DAY)
    jd1 = JD_POSIX_EPOCH + days.astype(float)
    jd2 = rem_ns.astype(float) / NS_PER_DAY
    return jd1, jd2


def utc_mjd(t_utc_ns):
    """UTC modified Julian date (day) as one float (resolution ~1 µs)."""
    jd1, jd2 = utc_jd(t_utc_ns)
    return (jd1 - MJD_ZERO) + jd2


def tai_jd(t_utc_ns):
    """TAI two-part JD from UTC POSIX nanoseconds (leap seconds from ERFA's built-in table)."""
    jd1, jd2 = utc_jd(t_utc_ns)
    return erfa.utctai(jd1, jd2)


def tt_jd(t_utc_ns):
    """TT two-part JD (TT = TAI + 32.184 s)."""
    return erfa.taitt(*tai_jd(t_utc_ns))


def ut1_minus_utc_s(t_utc_ns, eop: EarthOrientationTable | None = None):
    """UT1 - UTC (s): 0 without a table, else interpolated from it."""
    if eop is None:
        return np.zeros(np.shape(t_utc_ns)) if np.ndim(t_utc_ns) else 0.0
    return eop.at(utc_mjd(t_utc_ns))[0]


def ut1_jd(t_utc_ns, eop: EarthOrientationTable | None = None):
    """UT1 two-part JD (UT1 - UTC = 0 unless ``eop`` is given)."""
    jd1, jd2 = utc_jd(t_utc_ns)
    return erfa.utcut1(jd1, jd2, ut1_minus_utc_s(t_utc_ns, eop))


def polar_motion_rad(t_utc_ns, eop: EarthOrientationTable | None = None):
    """Polar motion ``(xp_rad, yp_rad)``: zero without a table."""
    if eop is None:
        z = np.zeros(np.shape(t_utc_ns)) if np.ndim(t_utc_ns) else 0.0
        return z, z
    _, xp, yp = eop.at(utc_mjd(t_utc_ns))
    return xp, yp


_UTC_RANGE_NS: tuple[int, int] | None = None


def utc_table_range_ns() -> tuple[int, int]:
    """``[first, end)`` UTC POSIX ns that the time scales serve without guessing.

    ERFA's leap-second table (``erfa.dat``) starts on 1960-01-01 (UTC before it is not
    defined) and calls a year "dubious" more than five years after its own release (no
    leap second is known there); ``end`` is the first instant of the first dubious year.
    """
    global _UTC_RANGE_NS
    if _UTC_RANGE_NS is None:
        import warnings

        year = 2020
        with warnings.catch_warnings():
            warnings.simplefilter("error", erfa.ErfaWarning)
            while year < 2200:
                try:
                    erfa.dat(year + 1, 1, 1, 0.0)
                except erfa.ErfaWarning:
                    break
                year += 1
        first = iso_to_ns("1960-01-01T00:00:00Z")
        _UTC_RANGE_NS = (first, iso_to_ns(f"{year + 1:04d}-01-01T00:00:00Z"))
    return _UTC_RANGE_NS
