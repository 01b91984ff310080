"""Tests of ground.contacts: cadence statistics and station visibility geometry.

Geometry references: the spherical-Earth elevation formula
``el = atan2(cos(g) - R/r, sin(g))`` for a satellite at central angle g (Vallado eq. 11-2
geometry), evaluated for an equatorial station where geodetic and geocentric up coincide;
and a two-body pass over a station placed on the ground track.
"""
import math

import numpy as np
import pytest

from ground import contacts as gc
from interfaces.astro import elements as el
from interfaces.astro import frames
from interfaces.astro.constants import WGS84_A_M
from interfaces.scenario_config import Contacts, Station, build

S = 1_000_000_000
EPOCH_NS = 1_798_761_600 * S   # 2027-01-01T00:00:00Z


def test_cadence_statistics():
    rng = np.random.default_rng(42)
    start, end = 0, 200 * 86400 * S
    cs = gc.cadence_contacts(start, end, 175 * 60.0, 20 * 60.0, 8 * 60.0, rng)
    starts = np.array([c.start_ns for c in cs]) / S
    gaps = np.diff(starts)
    assert len(cs) == pytest.approx(200 * 86400 / (175 * 60), abs=2)
    assert np.mean(gaps) == pytest.approx(175 * 60.0, rel=2e-3)
    assert gaps.min() >= 175 * 60 - 2 * 20 * 60 - 1e-6 and gaps.max() <= 175 * 60 + 2 * 20 * 60 + 1e-6
    # jitter uniform on +-20 min: mean 0, std 20/sqrt(3) min
    jit = starts - np.arange(1, len(cs) + 1) * 175 * 60.0
    assert abs(np.mean(jit)) < 60.0
    assert np.std(jit) == pytest.approx(20 * 60 / math.sqrt(3), rel=0.1)
    assert all(c.duration_s == 480.0 for c in cs)
    assert all(a.end_ns < b.start_ns for a, b in zip(cs, cs[1:]))


def test_cadence_is_seeded_and_validates():
    a = gc.cadence_contacts(0, 86400 * S, 10500.0, 1200.0, 480.0, np.random.default_rng(1))
    b = gc.cadence_contacts(0, 86400 * S, 10500.0, 1200.0, 480.0, np.random.default_rng(1))
    assert a == b
    with pytest.raises(ValueError):
        gc.cadence_contacts(0, S, 600.0, 400.0, 60.0, np.random.default_rng(1))


def test_elevation_against_spherical_formula():
    st = gc.GroundStation("eq", 0.0, 0.0, 0.0, 0.0)
    r = 6925e3
    g = np.radians(np.linspace(0.0, 25.0, 26))
    sat = np.stack([r * np.cos(g), np.zeros_like(g), r * np.sin(g)], axis=-1)
    ref = np.arctan2(np.cos(g) - WGS84_A_M / r, np.sin(g))
    ref[0] = np.pi / 2
    np.testing.assert_allclose(gc.elevation_rad(st, sat), ref, atol=1e-9)


def _two_body_track(n_s=86400, step=20):
    t_s = np.arange(0, n_s + 1, step, dtype=float)
    a, e, i = 6925.68e3, 0.0019, np.radians(35.008)
    n = math.sqrt(3.986004415e14 / a ** 3)
    nu = el.mean_to_true(n * t_s, e)
    r, _ = el.keplerian_to_cartesian(a, e, i, 0.7, 0.2, nu)
    return EPOCH_NS + (t_s * S).astype(np.int64), r


def test_station_under_the_orbit_sees_a_pass():
    t, r = _two_body_track()
    k = 1500                                     # any sample: put the station under it
    r_itrf = frames.gcrf_to_itrf_matrix(int(t[k])) @ r[k]
    lat, lon, _ = frames.itrf_to_geodetic(r_itrf)
    st = gc.GroundStation("under", float(lat), float(lon), 0.0, math.radians(10.0))
    cs = gc.station_contacts([st], t, r)
    hit = [c for c in cs if c.start_ns <= t[k] <= c.end_ns]
    assert len(hit) == 1
    assert hit[0].max_elevation_rad > math.radians(89.0)
    # overhead pass above 10 deg at 547 km lasts ~8-10 minutes
    assert 6 * 60 < hit[0].duration_s < 12 * 60


def test_station_contacts_consistent_with_elevation_and_mask():
    t, r = _two_body_track()
    st = gc.GroundStation.from_config(build(Station, {"name": "tainan", "lat_deg": 22.99, "lon_deg": 120.22,
                                                      "alt_km": 0.05, "min_elevation_deg": 10.0}))
    cs = gc.station_contacts([st], t, r)
    assert 1 <= len(cs) <= 10                      # a 35 deg orbit passes Tainan a few times a day
    m = frames.gcrf_to_itrf_matrix(t)
    elev = gc.elevation_rad(st, np.einsum("nij,nj->ni", m, r))
    inside = np.zeros(len(t), bool)
    for c in cs:
        inside |= (t >= c.start_ns) & (t <= c.end_ns)
        assert c.max_elevation_rad >= st.min_elevation_rad
    # every sample above the mask is inside a window; every sample inside is (almost) above it
    assert np.all(inside[elev >= st.min_elevation_rad])
    assert np.all(elev[inside] >= st.min_elevation_rad - math.radians(0.5))
    # high mask: fewer, shorter contacts
    st_hi = gc.GroundStation("tainan", st.lat_rad, st.lon_rad, st.alt_m, math.radians(40.0))
    hi = gc.station_contacts([st_hi], t, r)
    assert sum(c.duration_s for c in hi) < sum(c.duration_s for c in cs)


def test_contacts_from_config():
    cfg = {"mode": "cadence", "mean_interval_min": 175.0, "jitter_min": 20.0, "duration_min": 8.0,
           "stations": [{"name": "tainan", "lat_deg": 22.99, "lon_deg": 120.22, "alt_km": 0.05,
                         "min_elevation_deg": 10.0}]}
    cs = gc.contacts_from_config(build(Contacts, cfg), 0, 86400 * S, np.random.default_rng(3))
    assert 7 <= len(cs) <= 9 and cs[0].station == "cadence"
    t, r = _two_body_track()
    stations = build(Contacts, dict(cfg, mode="stations"))
    cs = gc.contacts_from_config(stations, int(t[0]), int(t[-1]), np.random.default_rng(3), t, r)
    assert cs and all(c.station == "tainan" for c in cs)
    with pytest.raises(ValueError):
        gc.contacts_from_config(stations, 0, 1, np.random.default_rng(3))
