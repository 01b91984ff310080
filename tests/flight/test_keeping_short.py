"""Ellipse keeping in a short closed-loop mission (scenarios/short_keeping.yaml, in-process).

The ellipse is set up with its e-vector 42 deg ahead of the i-vector, near the edge of the
deadband (~45 deg for a 1.5 km radial-cross-track floor with a de = 6.9 km, a di = 2.4 km).
Without keeping J2 would turn it on to ~63 deg (1.0 km) by the end; the keeping guidance
turns the i-vector to the other edge instead. Checks: a reset early in circumnavigation,
its cross-track delta-v close to the impulsive chord ``v sqrt(2) Delta i`` (a 90 deg turn of
an i-vector of magnitude Delta i), the firing rules, and the truth separation growing again.
"""
import math
import pathlib

import numpy as np
import pytest

from interfaces.messages import EventMsg, PhaseChangeMsg, RelativeStateMsg, ThrustCommandMsg, ThrusterEventMsg
from interfaces.scenario import load

SHORT = pathlib.Path(__file__).resolve().parents[2] / "scenarios" / "short_keeping.yaml"
DAY = 86400 * 10**9


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    from tools.analysis.summary import compute_summary
    from tools.runtime.inprocess import run_in_process
    from tools.runtime.mcap_io import read_messages

    out = tmp_path_factory.mktemp("keeping")
    run_in_process(load(SHORT), out)
    msgs = [m for _, m, _ in read_messages(str(out / "log.mcap"))]
    return compute_summary(str(out / "log.mcap")), msgs


def test_a_reset_early_in_circumnavigation_with_the_rules_kept(run):
    s, msgs = run
    assert s["ellipse_established"]
    t0 = next(m.t_ns for m in msgs if isinstance(m, PhaseChangeMsg) and m.to_phase == "circumnavigation")
    resets = [m for m in msgs if isinstance(m, EventMsg) and m.event_id == "keeping_i_reset"]
    assert resets and t0 <= resets[0].t_ns <= t0 + DAY
    assert s["max_burn_s"] <= 900.0 and s["min_gap_between_burns_s"] >= 95.6 * 60
    assert s["min_soc"] >= 0.3 and s["burns_refused"] == 0
    assert s["dv_by_phase_mps"]["keeping"] > 0.0


def test_reset_delta_v_is_the_chord_of_the_i_vector_turn(run):
    _, msgs = run
    sc = load(SHORT).data
    keep_w = {m.burn_id for m in msgs if isinstance(m, ThrustCommandMsg) and m.block == "keeping" and m.axis == "W"}
    dv = sum(m.dv_m_s for m in msgs if isinstance(m, ThrusterEventMsg) and m.kind == "stopped" and m.burn_id in keep_w)
    a = sc["target"]["initial_elements"]["a_km"] * 1e3
    v = math.sqrt(3.986004418e14 / a)
    di = math.radians(sc["flight"]["desired"]["delta_i_deg"])
    # from +45 deg to -45 deg of the e-vector: a 90 deg turn; 15-min arcs lose ~4 %
    assert dv == pytest.approx(v * math.sqrt(2.0) * di, rel=0.12)


def test_truth_separation_grows_again_after_the_reset(run):
    _, msgs = run
    sc = load(SHORT).data
    t0 = next(m.t_ns for m in msgs if isinstance(m, PhaseChangeMsg) and m.to_phase == "circumnavigation")
    rel = [(m.t_ns, m.r_chaser_target_rsw_m) for m in msgs if isinstance(m, RelativeStateMsg) and m.t_ns >= t0]
    t = np.array([r[0] for r in rel])
    rw = np.array([math.hypot(r[1][0], r[1][2]) for r in rel]) / 1e3
    first = rw[t <= t0 + DAY // 4].min()
    last = rw[t >= t[-1] - DAY].min()
    floor = sc["flight"]["keeping"]["min_rw_separation_km"]
    assert last >= floor and last > first + 0.1, (first, last)
