"""The default scenario (101 simulated days, full truth) meets issue 5's and issue 10's targets.

Targets from the paper (AAS 23-296: ellipse after a 41-day RPO with 29.4 m/s) and from
the ideal transfer (~10.5-12 m/s; aim <= 15 m/s before keeping), with every firing rule
kept; ellipse keeping over the first 30 days of circumnavigation: radial-cross-track
separation >= 1 km, along-track centre within +-2 km, keeping dV <= 8 m/s. Runs the same
components as `epg run`, in one process (~2 minutes).
"""
import math

import numpy as np
import pytest

from interfaces import scenario
from tools.runtime.inprocess import run_in_process
from tools.analysis.summary import compute_summary


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("default")
    facts = run_in_process(scenario.load(scenario.default_path()), out)
    assert facts["count_check"]["ok"]
    return out


@pytest.fixture(scope="module")
def summary(run_dir):
    return scenario.load(scenario.default_path()), compute_summary(str(run_dir / "log.mcap"))


def test_the_ellipse_is_set_up_within_the_papers_41_days_and_below_15_m_s(summary):
    _, s = summary
    assert s["ellipse_established"]
    assert s["rpo_days"] <= 41.0
    assert s["total_dv_mps"] - s["dv_by_phase_mps"].get("keeping", 0.0) <= 15.0


def test_every_firing_rule_holds(summary):
    sc, s = summary
    d = sc.config
    period_s = 2 * math.pi * math.sqrt((d["target"]["initial_elements"]["a_km"] * 1e3) ** 3 / 3.986004415e14)
    assert s["max_burn_s"] <= d["chaser"]["thruster"]["max_firing_s"]
    assert s["min_gap_between_burns_s"] >= d["flight"]["charging_orbits"] * period_s
    assert s["min_soc"] >= d["chaser"]["battery"]["min_soc"]
    assert s["burns_refused"] == 0 and s["tc_rejected"] == 0


def test_the_ellipse_has_the_ideal_size_for_the_desired_relative_elements(summary):
    sc, s = summary
    des = sc.config.flight.desired
    a_km = 6922.5  # mean semi-major axis (mission-physics notes)
    ideal = {"radial": 2 * a_km * des["delta_e"], "along_track": 4 * a_km * des["delta_e"],
             "cross_track": 2 * a_km * math.radians(des["delta_i_deg"])}  # 13.9 x 27.7 x 4.8 km
    for k, v in ideal.items():
        assert s["ellipse_km"][k] == pytest.approx(v, rel=0.2), k


def test_keeping_holds_the_ellipse_for_30_days_of_circumnavigation(run_dir):
    from interfaces.messages import PhaseChangeMsg, RelativeStateMsg, ThrustCommandMsg, ThrusterEventMsg
    from tools.runtime.mcap_io import read_messages

    msgs = [m for _, m, _ in read_messages(str(run_dir / "log.mcap"))]
    t0 = next(m.t_ns for m in msgs if isinstance(m, PhaseChangeMsg) and m.to_phase == "circumnavigation")
    t1 = t0 + 30 * 86400 * 10**9
    r = np.array([m.r_chaser_target_rsw_m for m in msgs if isinstance(m, RelativeStateMsg) and t0 <= m.t_ns <= t1])
    assert np.min(np.hypot(r[:, 0], r[:, 2])) >= 1000.0                 # 600 s samples (dense: 1.61 km measured)
    per_orbit = int(round(95.6 * 60 / 600))                               # orbit-mean along-track centre
    centre = np.convolve(r[:, 1], np.ones(per_orbit) / per_orbit, mode="valid")
    assert np.max(np.abs(centre)) <= 2000.0
    keep = {m.burn_id for m in msgs if isinstance(m, ThrustCommandMsg) and m.block == "keeping"}
    dv = sum(m.dv_m_s for m in msgs if isinstance(m, ThrusterEventMsg) and m.kind == "stopped"
             and m.burn_id in keep and m.t_ns <= t1)
    assert 0.0 < dv <= 8.0
