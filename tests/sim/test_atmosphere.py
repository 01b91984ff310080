"""NRLMSISE-00 called through the Fortran pointer equals pymsis.calculate(version=0)."""
import numpy as np
import pymsis
import pytest

from sim.environment.atmosphere import Nrlmsise00, density_kg_m3, itrf_to_geodetic
from interfaces.astro import frames


@pytest.mark.parametrize("mode, switch", [("three_hourly", -1), ("daily", 1)])
def test_density_equals_pymsis(mode, switch):
    atm = Nrlmsise00(150.0, 150.0, 15.0, mode)
    rng = np.random.default_rng(7)
    for _ in range(20):
        lat, lon, alt = rng.uniform(-80, 80), rng.uniform(-180, 180), rng.uniform(300, 800)
        sec = float(rng.integers(0, 86400))
        when = np.datetime64("2024-06-01T00:00:00") + np.timedelta64(int(sec), "s")
        ref = pymsis.calculate(when, lon, lat, alt, 150.0, 150.0, [[15.0] * 7], version=0,
                               geomagnetic_activity=switch)[..., 0].item()
        with atm.lock:
            atm.activate()
            ours = density_kg_m3(atm.fn, atm.buf, atm.out, atm.n, 153.0, sec,
                                 np.radians(lat), np.radians(lon), alt * 1e3)
        # same float32 Fortran core; inputs rounded identically up to float32 (1e-6 relative)
        assert ours == pytest.approx(ref, rel=1e-6)


def test_ap_mode_rejected():
    with pytest.raises(ValueError, match="force_model.drag.ap_mode"):
        Nrlmsise00(150.0, 150.0, 15.0, "hourly")


def test_numba_geodetic_matches_erfa():
    """The closed form (Heikkinen) against ERFA's gc2gd (Fukushima's method), from the surface
    to beyond LEO, poles and equator included."""
    rng = np.random.default_rng(2)
    pts = [rng.normal(size=3) for _ in range(2000)]
    pts += [np.array(v, float) for v in ((0, 0, 1), (0, 0, -1), (1, 0, 0), (0, -1, 0), (1, 1, 1e-9), (1e-9, 0, 1))]
    for u in pts:
        r = u * rng.uniform(6.36e6, 8.0e6) / np.linalg.norm(u)
        lat, lon, h = itrf_to_geodetic(r[0], r[1], r[2], 6378137.0, 1 / 298.257223563)
        la, lo, hh = frames.itrf_to_geodetic(r)
        # 5e-12 rad = 30 um, 1e-7 m height: far below MSIS' own 6 cm float32 altitude step
        assert abs(lat - la) < 5e-12 and abs(h - hh) < 1e-7
        assert abs(lon - lo) < 1e-12 or (abs(abs(lon - lo) - 2 * np.pi) < 1e-12) or np.hypot(r[0], r[1]) < 1e-3
