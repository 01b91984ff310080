"""The default scenario (101 simulated days, full truth) meets issue 5's targets.

Targets from the paper (AAS 23-296: ellipse after a 41-day RPO with 29.4 m/s) and from
the ideal transfer (~10.5-12 m/s; aim <= 15 m/s), with every firing rule kept. Runs the
same components as `epg run`, in one process (~1 minute).
"""
import math

import pytest

from interfaces import scenario
from tools.runtime.inprocess import run_in_process
from tools.analysis.summary import compute_summary


@pytest.fixture(scope="module")
def summary(tmp_path_factory):
    sc = scenario.load(scenario.default_path())
    out = tmp_path_factory.mktemp("default")
    facts = run_in_process(sc, out)
    assert facts["count_check"]["ok"]
    return sc, compute_summary(str(out / "log.mcap"))


def test_the_ellipse_is_set_up_within_the_papers_41_days_and_below_15_m_s(summary):
    _, s = summary
    assert s["ellipse_established"]
    assert s["rpo_days"] <= 41.0
    assert s["total_dv_mps"] <= 15.0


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
