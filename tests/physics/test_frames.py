"""Frames and time scales against ERFA's one-call routines (c2t06a, gd2gc) used directly."""
import erfa
import numpy as np

from interfaces.astro import frames
from interfaces.astro import timescales as ts
from interfaces.timeutil import iso_to_ns

T0_NS = iso_to_ns("2024-06-01T00:00:00Z")


def test_time_scales_2024():
    # TT - UTC = 37 s (leap seconds since 2017) + 32.184 s; exact to float resolution (~10 µs)
    tt1, tt2 = ts.tt_jd(T0_NS)
    u1, u2 = ts.utc_jd(T0_NS)
    assert abs(((tt1 - u1) + (tt2 - u2)) * 86400.0 - 69.184) < 1e-5


def test_gcrf_to_itrf_matches_c2t06a():
    rng = np.random.default_rng(1)
    t = T0_NS + (rng.uniform(0, 101 * 86400, 20) * 1e9).astype(np.int64)
    m = frames.gcrf_to_itrf_matrix(t)
    u1, u2 = ts.utc_jd(t)
    tt1, tt2 = erfa.taitt(*erfa.utctai(u1, u2))
    ref = erfa.c2t06a(tt1, tt2, u1, u2, 0.0, 0.0)  # UT1 = UTC, no polar motion (documented)
    # 1e-15 rad is float rounding (7 nm at 7000 km)
    assert np.max(np.abs(m - ref)) < 1e-14


def test_node_interpolation_error_small():
    nodes = frames.EarthOrientationNodes(T0_NS)
    r = np.array([6903009.9, 362496.3, 0.0])
    worst = 0.0
    for t in np.linspace(0.0, 7 * 86400.0, 57):
        exact = frames.gcrf_to_itrf_matrix(T0_NS + int(round(t * 1e9)))
        worst = max(worst, np.linalg.norm((nodes.matrix(t) - exact) @ r))
    # 1 mm at 7000 km: two orders below the 0.1 m J2 validation budget (notes: ~0.2 mm expected)
    assert worst < 1e-3


def test_geodetic_round_trip():
    lat = np.radians([22.99, -45.0, 89.9])
    lon = np.radians([120.22, -70.0, 10.0])
    alt = np.array([50.0, 547_000.0, 0.0])
    r = frames.geodetic_to_itrf(lat, lon, alt)
    la, lo, h = frames.itrf_to_geodetic(r)
    # 1e-12 rad ~ 6 µm and 1 µm height: float rounding of the ERFA iteration
    assert np.allclose(la, lat, atol=1e-12) and np.allclose(lo, lon, atol=1e-12)
    assert np.allclose(h, alt, atol=1e-6)
    # equator, prime meridian: x = a (WGS84)
    assert np.allclose(frames.geodetic_to_itrf(0.0, 0.0, 0.0), [6378137.0, 0.0, 0.0], atol=1e-6)


def test_rsw_matrix_orthonormal():
    m = frames.rsw_matrix([7e6, 0.0, 0.0], [0.0, 7.5e3, 10.0])
    assert np.allclose(m @ m.T, np.eye(3), atol=1e-15)
    assert np.allclose(m[0], [1, 0, 0]) and m[1, 1] > 0.99 and m[2, 2] > 0.99


def test_with_eop_table_matches_c2t06a():
    mjd = np.arange(60460.0, 60470.0)
    eop = ts.EarthOrientationTable(mjd, -0.0201 - 0.0002 * (mjd - 60460.0),
                                   np.full(10, 1.6e-7), np.full(10, 2.2e-6))
    t = T0_NS + 43_200 * 10**9   # MJD 60462.5
    u1, u2 = ts.utc_jd(t)
    tt1, tt2 = erfa.taitt(*erfa.utctai(u1, u2))
    ut1, ut2 = erfa.utcut1(u1, u2, -0.0206)
    ref = erfa.c2t06a(tt1, tt2, ut1, ut2, 1.6e-7, 2.2e-6)
    assert np.max(np.abs(frames.gcrf_to_itrf_matrix(t, eop) - ref)) < 1e-14
    nodes = frames.EarthOrientationNodes(T0_NS, eop=eop)
    r = np.array([6903009.9, 362496.3, 0.0])
    # node scheme with DUT1 / polar motion interpolated: < 1 mm at 7000 km
    assert np.linalg.norm((nodes.matrix(43_200.0) - ref) @ r) < 1e-3
