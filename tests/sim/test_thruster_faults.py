"""sim.thruster_faults and the truth's thrust with faults: analytic mass flow, delta-v and direction."""
import math

import numpy as np
import pytest

from interfaces import faults as F
from interfaces.astro.constants import G0_M_S2
from interfaces.messages import EventMsg, ThrustCommandMsg, ThrusterEventMsg
from interfaces.scenario import default_path, parse
from sim.forces.thrust import accel_thrust
from sim.thruster_faults import ThrusterTruth
from tools.runtime import composition

SHORT_TEXT = (default_path().parent / "short_setup.yaml").read_text()
HOUR = 3600 * 10**9
DAY = 24 * HOUR


def _scenario(extra: str = ""):
    return parse(SHORT_TEXT + "\n" + extra, "short+faults.yaml")


def _plan(extra: str, seed: int = 1):
    sc = _scenario(extra).with_overrides(seed=seed)
    return composition.run_plan(sc), sc


def _cmd(burn_id=1, start_ns=HOUR, dur_s=600, axis="S", sign=1, t_ns=0):
    return ThrustCommandMsg(t_ns, burn_id, start_ns, start_ns + dur_s * 10**9, axis, sign, 0.006, "u_cor")


def test_misfire_cut_short_stuck_off_degraded_and_loss():
    plan, sc = _plan("faults:\n"
                     "  - {kind: misfire, burns: [2]}\n"
                     "  - {kind: cut_short, burns: [3], fraction: 0.25}\n"
                     "  - {kind: stuck_off, start_days: 1.0, end_days: 2.0}\n"
                     "  - {kind: degraded, start_days: 3.0, level_fraction: 0.7}\n"
                     "  - {kind: thruster_loss, start_days: 5.0}\n")
    e = sc.epoch_ns
    th = ThrusterTruth(plan, e, 100.0)
    nominal = th.execute(_cmd(1, e + HOUR))
    assert (nominal.thrust_n, nominal.stop_ns, nominal.direction_rsw, nominal.notes) == (0.006, e + HOUR + 600 * 10**9, None, ())
    assert th.execute(_cmd(2, e + HOUR)).thrust_n == 0.0
    cut = th.execute(_cmd(3, e + HOUR))
    assert cut.stop_ns == e + HOUR + 150 * 10**9 and cut.thrust_n == 0.006
    assert th.execute(_cmd(4, e + DAY + HOUR)).thrust_n == 0.0                     # inside the stuck window
    into = th.execute(_cmd(5, e + DAY - 100 * 10**9))                               # runs into it: stops there
    assert into.stop_ns == e + DAY and into.thrust_n == 0.006
    assert th.execute(_cmd(6, e + 3 * DAY + HOUR)).thrust_n == pytest.approx(0.7 * 0.006, rel=1e-15)
    lost = th.execute(_cmd(7, e + 5 * DAY - 300 * 10**9))
    assert lost.stop_ns == e + 5 * DAY
    assert th.execute(_cmd(8, e + 6 * DAY)).thrust_n == 0.0
    assert all(th.execute(_cmd(k, e + HOUR)).notes for k in (2, 3))


def test_pointing_error_is_a_unit_vector_at_the_drawn_cone_angle():
    plan, sc = _plan("dispersions: {per_run: {thruster.pointing_bias_deg: {sigma: 2.0}}}", seed=4)
    th = ThrusterTruth(plan, sc.epoch_ns, 100.0)
    cone = math.radians(plan.drawn["thruster.pointing_bias_deg"])
    for axis, k in (("R", 0), ("S", 1), ("W", 2)):
        for sign in (1, -1):
            d = np.array(th.execute(_cmd(axis=axis, sign=sign)).direction_rsw)
            assert np.linalg.norm(d) == pytest.approx(1.0, abs=1e-15)
            assert sign * d[k] == pytest.approx(math.cos(cone), abs=1e-15)


def test_level_bias_and_per_firing_noise_are_reproducible_by_burn_id():
    plan, sc = _plan("dispersions: {per_run: {thruster.level_bias_fraction: {sigma: 0.03}},"
                     " per_firing: {thruster.level_sigma_fraction: 0.03}}", seed=2)
    th = ThrusterTruth(plan, sc.epoch_ns, 100.0)
    levels = [th.execute(_cmd(k)).thrust_n for k in range(1, 400)]
    again = ThrusterTruth(plan, sc.epoch_ns, 100.0)
    assert again.execute(_cmd(57)).thrust_n == levels[56]
    ratio = np.array(levels) / (0.006 * (1 + plan.drawn["thruster.level_bias_fraction"]))
    assert abs(ratio.mean() - 1.0) < 4 * 0.03 / math.sqrt(len(levels))
    assert 0.03 * 0.85 < ratio.std() < 0.03 * 1.15


def test_kernel_direction_along_an_axis_and_tilted():
    """a = F/m d in RSW: along S it is F/m (W x R); tilted by theta towards W its W part is F/m sin(theta)."""
    r = np.array([7.0e6, 1.0e5, -2.0e5])
    v = np.array([100.0, 7.0e3, 1.5e3])
    R = r / np.linalg.norm(r)
    W = np.cross(r, v) / np.linalg.norm(np.cross(r, v))
    S = np.cross(W, R)
    out = np.empty(3)
    accel_thrust(r, v, 4.0, 0.0, 1.0, 0.0, 0.006, out)
    assert np.allclose(out, 0.0015 * S, rtol=0, atol=1e-18)
    th = math.radians(3.0)
    accel_thrust(r, v, 4.0, 0.0, math.cos(th), math.sin(th), 0.006, out)
    assert out @ W == pytest.approx(0.0015 * math.sin(th), rel=1e-12)
    assert out @ S == pytest.approx(0.0015 * math.cos(th), rel=1e-12)


def _fly(sc, cmd, until_ns):
    sim = composition.build_sim(sc)
    sim.on_message(cmd)
    return sim.update(until_ns)


def _stopped(msgs):
    return next(m for m in msgs if isinstance(m, ThrusterEventMsg) and m.kind == "stopped")


def test_truth_misfire_uses_no_propellant_and_gives_no_delta_v():
    sc = _scenario("faults: [{kind: misfire, burns: [1]}]")
    e = sc.epoch_ns
    msgs = _fly(sc, _cmd(1, e + HOUR, t_ns=e), e + 2 * HOUR)
    stop = _stopped(msgs)
    assert stop.dv_m_s == 0.0 and stop.mass_kg == 4.0
    assert any(isinstance(m, EventMsg) and m.event_id == "fault_injected" and "misfire" in m.text for m in msgs)
    assert any(isinstance(m, EventMsg) and m.event_id == "fault_planned" and m.t_ns == e for m in msgs)


def test_a_thruster_that_believes_it_fired_reports_the_commanded_delta_v():
    """reports: commanded: no thrust, no propellant used, but the 'stopped' event says F t / m."""
    sc = _scenario("faults: [{kind: thruster_loss, start_days: 0.0, reports: commanded}]")
    e = sc.epoch_ns
    stop = _stopped(_fly(sc, _cmd(1, e + HOUR, dur_s=600, t_ns=e), e + 2 * HOUR))
    assert stop.mass_kg == 4.0
    assert stop.dv_m_s == pytest.approx(0.006 * 600.0 / 4.0, rel=1e-12)
    plan, _ = _plan("faults: [{kind: misfire, burns: [2], reports: commanded}, {kind: stuck_off, start_days: 1.0,"
                    " end_days: 2.0}]")
    th = ThrusterTruth(plan, e, 100.0)
    assert th.execute(_cmd(2, e + HOUR)).report_commanded and th.execute(_cmd(2, e + HOUR)).thrust_n == 0.0
    assert not th.execute(_cmd(3, e + DAY + HOUR)).report_commanded          # stuck off, reported as it is
    assert not th.execute(_cmd(4, e + HOUR)).report_commanded                # a nominal firing


def test_truth_level_and_isp_errors_follow_the_rocket_equation():
    """Mass used = F (1 + b) t / (Isp (1 + c) g0); delta-v = Isp (1 + c) g0 ln(m0 / m1)."""
    sc = _scenario("dispersions: {per_run: {thruster.level_bias_fraction: {sigma: 0.05},"
                   " thruster.isp_bias_fraction: {sigma: 0.05}}}").with_overrides(seed=3)
    plan = composition.run_plan(sc)
    b, c = plan.drawn["thruster.level_bias_fraction"], plan.drawn["thruster.isp_bias_fraction"]
    assert abs(b) > 1e-3 and abs(c) > 1e-3
    e = sc.epoch_ns
    stop = _stopped(_fly(sc, _cmd(1, e + HOUR, dur_s=600, t_ns=e), e + 2 * HOUR))
    isp = 100.0 * (1 + c)
    used = 0.006 * (1 + b) * 600.0 / (isp * G0_M_S2)
    assert 4.0 - stop.mass_kg == pytest.approx(used, rel=1e-9)
    assert stop.dv_m_s == pytest.approx(isp * G0_M_S2 * math.log(4.0 / (4.0 - used)), rel=1e-9)


def test_nominal_runs_do_not_build_a_plan():
    assert composition.run_plan(_scenario()) is None
    assert F.parse_faults(None, "x") == F.FaultPlan()
