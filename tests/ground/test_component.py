"""The ground component in a closed loop with the truth simulator (in-process, short runs)."""
import numpy as np
import pytest

from flight.telecommand import UplinkVerifier
from ground.contacts import GroundStation, elevation_rad
from interfaces import scenario
from interfaces.astro import frames
from interfaces.keys import load_uplink_key
from tools.runtime.inprocess import run_in_process
from tools.runtime.mcap_io import read_messages

ROOT = scenario.default_path().parent


def _run(name, days, tmp_path_factory):
    sc = scenario.load(ROOT / f"{name}.yaml").with_overrides(days=days)
    out = tmp_path_factory.mktemp(name)
    run_in_process(sc, out)
    by_topic = {}
    for topic, msg, _ in read_messages(str(out / "log.mcap")):
        by_topic.setdefault(topic, []).append(msg)
    return sc, by_topic


@pytest.fixture(scope="module")
def cadence(tmp_path_factory):
    return _run("ep_gemini", 1.0, tmp_path_factory)


@pytest.fixture(scope="module")
def stations(tmp_path_factory):
    return _run("ep_gemini_stations", 1.0, tmp_path_factory)


def test_cadence_contacts_average_the_configured_interval_and_uplink_authenticated_frames(cadence):
    sc, log = cadence
    c = sc.config.ground.contacts
    n = len(log["epg/ground/contact"])
    assert abs(n - 1440 / c.mean_interval_min) <= 1.5  # jitter is a fraction of the interval
    frames_ = log["epg/ground/uplink"]
    assert len(frames_) >= n - 1
    up = sc.config.ground.uplink
    ver = UplinkVerifier(load_uplink_key(up.key_env, up.key_file), window=up.window,
                         max_age_ns=3600 * 10**9, key_id=up.key_id)
    for f in frames_:
        ok, reason, payload = ver.verify(bytes.fromhex(f.frame_hex), f.t_ns)
        assert ok, reason
        assert {"target", "chaser"} <= set(payload)


def test_each_estimate_uses_every_fix_stored_since_the_previous_contact(cadence):
    _, log = cadence
    for sc in ("target", "chaser"):
        fixes = log[f"epg/sim/gnss/{sc}"]
        downs = log[f"epg/ground/downlink/{sc}"]
        t_prev = -1
        for d in downs:
            expected = sum(1 for f in fixes if t_prev < f.t_ns <= d.t_ns)
            assert d.n_fixes == expected  # store and forward: nothing lost, nothing twice
            t_prev = d.t_ns


def test_mean_estimates_are_near_circular_and_consistent_with_the_paper_orbit(cadence):
    _, log = cadence
    est = log["epg/ground/estimate/target"]
    a = np.array([e.a_m for e in est])
    e = np.hypot([m.ex for m in est], [m.ey for m in est])
    # mission-physics notes: mean a ~3 km below the osculating 6925.68 km, mean e ~0.0008
    assert np.all(np.abs(a - 6922.5e3) < 1.0e3)
    assert np.all(np.abs(e - 0.0008) < 2e-4)


def test_station_contacts_happen_only_while_the_spacecraft_is_above_the_mask(stations):
    sc, log = stations
    st = [GroundStation.from_config(s) for s in sc.config.ground.contacts.stations]
    contacts = log["epg/ground/contact"]
    assert len(contacts) >= 8  # ~6 passes a day per spacecraft over southern Taiwan at i = 35 deg
    for c in contacts:
        fixes = log[f"epg/sim/gnss/{c.spacecraft}"]
        mid = (c.t_ns + c.end_ns) // 2
        f = min(fixes, key=lambda x: abs(x.t_ns - mid))
        assert abs(f.t_ns - mid) <= 30 * 10**9
        r_itrf = frames.gcrf_to_itrf_matrix(f.t_ns) @ np.array(f.r_gcrf_m)
        station = next(s for s in st if s.name == c.station)
        assert elevation_rad(station, r_itrf[None, :])[0] > station.min_elevation_rad
    assert log.get("epg/ground/uplink"), "a chaser pass must carry uplinks"
