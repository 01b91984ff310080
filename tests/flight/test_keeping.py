"""Keeping guidance: e/i separation geometry against brute force, deadband, collision guard.

The guard is driven into a risk by uplinked elements that put the chaser nearly on the
target (no relative e or i vector, 200 m along-track): the predicted range over the next day
is below the 0.5 km threshold, so the guidance stops its sequence, raises an event and asks
for an along-track firing that drifts the chaser away; once the predicted range is back above
twice the threshold it raises a second event and keeping resumes.
"""
import math

import numpy as np
import pytest

from flight.blocks import u_cor
from flight.guidance.base import GuidanceContext
from flight.guidance.config import GuidanceConfig, KeepingConfig
from flight.guidance.keeping import (KeepingGuidance, KeepStep, deadband_rad, ei_angle_rad, predict_min_range,
                                     relative_positions_m, rw_min_separation_m)
from flight.onboard_state import OnboardState
from flight.targets import Desired

S = 1_000_000_000
A = 6922.5e3
I = math.radians(35.008)
ADE, ADI = A * 0.001, A * math.radians(0.02)      # 6.92 km, 2.42 km


def brute_force_rw_min(ade, adi, phi):
    """min over u of sqrt(R^2 + N^2) with R = -ade cos(u), N = adi sin(u - theta_i), theta_e = 0."""
    u = np.linspace(0.0, 2 * math.pi, 200_001)
    return float(np.min(np.hypot(ade * np.cos(u), adi * np.sin(u + phi))))


@pytest.mark.parametrize("phi_deg", [0.0, 30.0, 45.0, 64.0, 80.0, 90.0, 120.0, -45.0])
def test_rw_separation_formula_matches_brute_force(phi_deg):
    phi = math.radians(phi_deg)
    assert rw_min_separation_m(ADE, ADI, phi) == pytest.approx(brute_force_rw_min(ADE, ADI, phi), abs=0.5)


def test_parallel_vectors_give_the_smaller_semi_axis_and_perpendicular_zero():
    assert rw_min_separation_m(ADE, ADI, 0.0) == pytest.approx(ADI, rel=1e-12)
    assert rw_min_separation_m(ADE, ADI, 0.5 * math.pi) == pytest.approx(0.0, abs=1e-6)


def test_deadband_is_the_inverse_of_the_separation():
    for sep in (1000.0, 1500.0, 2000.0):
        phi = deadband_rad(ADE, ADI, sep)
        assert rw_min_separation_m(ADE, ADI, phi) == pytest.approx(sep, abs=0.01)
    assert deadband_rad(ADE, ADI, 3000.0) == 0.0          # above a di: no angle is enough


def _payload(t_ns, dex=0.0, dey=0.0, di=0.0, draan=0.0, y_m=0.0, da=0.0):
    tgt = {"epoch_ns": t_ns, "a_m": A, "ex": 8e-4, "ey": 0.0, "i_rad": I, "raan_rad": 0.05, "u_rad": 1.0}
    du = y_m / A - math.cos(I) * draan
    ch = {"epoch_ns": t_ns, "a_m": A + da, "ex": 8e-4 + dex, "ey": dey, "i_rad": I + di, "raan_rad": 0.05 + draan,
          "u_rad": 1.0 + du, "n_fixes": 170}
    return {"target": tgt, "chaser": ch}


def _guidance(nav):
    desired = Desired(0.0, 0.001, math.radians(0.02), 0.0, 0.0, 0.0, True)
    ctx = GuidanceContext(nav, desired, GuidanceConfig(), 900.0, 1.0, 50e3, lambda: 0.006 / 4.0)
    return KeepingGuidance(ctx, KeepingConfig(enabled=True), 0)


def test_predicted_range_follows_the_relative_ellipse():
    nav = OnboardState(700 * 60.0)
    nav.set_uplink(_payload(0, dex=0.001, di=math.radians(0.02), y_m=0.0))
    rng, _ = predict_min_range(nav, 0, 86400.0)
    # parallel e/i vectors centred on the target: R = -a de cos u, T = 2 a de sin u, N = a di sin u,
    # so the range is smallest where T = N = 0: the radial semi-axis a de
    assert rng == pytest.approx(ADE, rel=0.01)
    rel = nav.relative_at(0)
    assert ei_angle_rad(rel) == pytest.approx(0.0, abs=1e-9)
    # radial and cross-track amplitudes of the linear map: a de and a di
    r = relative_positions_m(rel, np.linspace(0, 2 * math.pi, 721))
    assert np.ptp(r[0]) / 2 == pytest.approx(ADE, rel=1e-3) and np.ptp(r[2]) / 2 == pytest.approx(ADI, rel=1e-3)


@pytest.mark.parametrize("step,state,dropped", [
    (KeepStep.E_RESET, u_cor.TransferState.HOLD, True),       # half of an e-vector pair flown
    (KeepStep.E_RESET, u_cor.TransferState.START, False),     # nothing flown yet
    (KeepStep.COAST, u_cor.TransferState.HOLD, False),        # a centring transfer: closed loop on y
])
def test_an_interrupted_e_vector_pair_is_planned_again(step, state, dropped):
    nav = OnboardState(700 * 60.0)
    nav.set_uplink(_payload(0, dex=0.001, di=math.radians(0.02), y_m=3000.0))
    g = _guidance(nav)
    g.step = step
    g.transfer = tr = u_cor.AlongTrackTransfer("keeping", 0.0, 86400.0, 300.0)
    tr.state = state
    g.on_interrupted(0)
    assert (g.transfer is None) is dropped
    assert [e.event_id for e in g.drain_events()] == (["e_cor_replanned"] if dropped else [])
    assert g.step is step                    # an e-vector reset goes on, sized from fresh data


def test_guard_stops_the_sequence_fires_away_and_resumes():
    nav = OnboardState(700 * 60.0)
    nav.set_uplink(_payload(0, y_m=200.0))
    g = _guidance(nav)
    g.step = KeepStep.I_RESET                                     # a sequence under way ...
    g.transfer = u_cor.AlongTrackTransfer("keeping", 0.0, 86400.0, 300.0)
    it = g.intent(nav.relative_at(0), 0)
    ev = g.drain_events()
    assert [e.event_id for e in ev] == ["collision_risk"] and ev[0].severity == "warning"
    assert g.step is KeepStep.AVOID and g.transfer is None        # ... is stopped
    # avoidance: along-track, Delta a below the drift-free value so the chaser (ahead, y > 0) drifts further ahead
    assert it is not None and it.axis == "S" and it.sign == -1 and it.block == "keeping"
    rel = nav.relative_at(0)
    dadot = 2 * it.duration_s * (0.006 / 4.0) / math.sqrt(3.986004418e14 / A ** 3)
    drift_per_day = -1.5 * math.sqrt(3.986004418e14 / A ** 3) * (-dadot) * 86400.0
    assert drift_per_day == pytest.approx(2000.0, rel=0.25)        # avoid_drift_km_per_day = 2
    assert rel.along_track_m > 0
    # still at risk, Delta a already at the avoidance level: hold (no firing), no new event
    nav2 = OnboardState(700 * 60.0)
    nav2.set_uplink(_payload(0, y_m=300.0, da=-14.0))
    g.ctx = GuidanceContext(nav2, g.ctx.desired, g.ctx.cfg, 900.0, 1.0, 50e3, g.ctx.accel_m_s2)
    assert g.intent(nav2.relative_at(0), 0) is None and not g.drain_events()
    # later the chaser is 3 km ahead on a safe ellipse: the guard clears and keeping resumes
    nav3 = OnboardState(700 * 60.0)
    nav3.set_uplink(_payload(0, dex=0.001, di=math.radians(0.02), y_m=3000.0))
    g.ctx = GuidanceContext(nav3, g.ctx.desired, g.ctx.cfg, 900.0, 1.0, 50e3, g.ctx.accel_m_s2)
    g.intent(nav3.relative_at(0), 0)
    assert [e.event_id for e in g.drain_events()] == ["collision_risk_cleared"]
    assert g.step is not KeepStep.AVOID and g.n_guard == 1


def _controller(keeping):
    import copy

    from flight.controller import FlightController
    from flight.telecommand import UplinkVerifier
    from interfaces.scenario import default_path, load

    sc = load(default_path())
    data = copy.deepcopy(sc.data)
    data["flight"]["keeping"] = keeping
    fc = FlightController(data, np.random.default_rng(0), verifier=UplinkVerifier(bytes(range(32)), 64, 3600 * S,
                                                                                     key_id="k1"))
    from interfaces.messages import IlluminationMsg

    fc.on_message(IlluminationMsg(sc.epoch_ns, 1.0, (1.0, 0.0, 0.0), (1.0, 0.0, 0.0)))   # battery stays full
    return fc, sc.epoch_ns


def _enter_circumnavigation(fc, t):
    from flight.phases import Phase, PhaseMachine

    fc.machine = PhaseMachine(t, Phase.CIRCUMNAVIGATION, fc.machine.firing_phases)
    fc.guidance = fc._guidance_for(Phase.CIRCUMNAVIGATION, t)


def _inputs(fc, ep, t, **rel):
    from interfaces.astro.elements import keplerian_to_cartesian
    from interfaces.messages import GnssFixMsg, IlluminationMsg, UplinkFrameMsg
    from interfaces.uplink_frame import PAYLOAD_SCHEMA, encode_payload, pack_frame

    pl = _payload(t - 600 * S, **rel)
    for side in ("target", "chaser"):
        pl[side]["epoch_t_s"] = (pl[side].pop("epoch_ns") - ep) / S
        pl[side]["sigma"] = {"a_m": 1.0, "ex": 1e-6, "ey": 1e-6, "i_rad": 1e-6, "raan_rad": 1e-6, "u_rad": 1e-6}
    pl["schema"] = PAYLOAD_SCHEMA
    key = bytes(range(32))
    fc.on_message(UplinkFrameMsg(t, 1, pack_frame(key, "k1", 1, t, encode_payload(pl)).hex()))
    fc.on_message(IlluminationMsg(t - 60 * S, 1.0, (1.0, 0.0, 0.0), (1.0, 0.0, 0.0)))
    r, v = keplerian_to_cartesian(A, 0.0, I, 0.05, 0.0, 0.0)
    fc.on_message(GnssFixMsg(t - 60 * S, "chaser", tuple(np.asarray(r)), tuple(np.asarray(v)), 5.0, 0.05))


def _circumnavigating_200_m_along_track(keeping):
    """A controller with flight.keeping ``keeping``, in circumnavigation 60 days after the epoch, fed the
    chaser 200 m along-track of the target (y = 200 m); returns it, that time (ns) and its outputs then."""
    fc, ep = _controller(keeping)
    t = ep + 60 * 86400 * S
    _enter_circumnavigation(fc, t)
    _inputs(fc, ep, t, y_m=200.0)
    return fc, t, fc.update(t)


def test_controller_sends_the_guard_event_and_the_avoidance_firing():
    from interfaces.messages import EventMsg, ThrustCommandMsg

    fc, t, outs = _circumnavigating_200_m_along_track({"enabled": True})
    assert any(isinstance(m, EventMsg) and m.event_id == "collision_risk" for m in outs)
    cmd = [m for m in outs if isinstance(m, ThrustCommandMsg)]
    assert len(cmd) == 1 and cmd[0].block == "keeping" and cmd[0].axis == "S" and cmd[0].sign == -1
    assert cmd[0].start_ns >= t and cmd[0].stop_ns - cmd[0].start_ns <= 900 * S


def test_keeping_disabled_never_fires_in_circumnavigation():
    from interfaces.messages import EventMsg, ThrustCommandMsg

    fc, t, outs = _circumnavigating_200_m_along_track({"enabled": False})
    assert fc.guidance is None and not fc.machine.may_fire
    assert not [m for m in outs if isinstance(m, ThrustCommandMsg)]
    assert not [m for m in outs if isinstance(m, EventMsg) and m.event_id.startswith("collision")]


@pytest.mark.parametrize("seed", range(12))
def test_keeping_decides_the_same_without_the_guard_bounds(seed, monkeypatch):
    """Random relative ellipses (some within the guard's reach, some far), every keeping step:
    the planning step with the guard's lower bounds (which skip the grid when it is surely
    clear) gives the same firing, events and state as with the grid always computed."""
    import flight.guidance.keeping as keeping

    rng = np.random.default_rng(600 + seed)
    for k in range(8):
        nav = OnboardState(700 * 60.0)
        nav.set_uplink(_payload(0, dex=rng.normal(0, 1e-3), dey=rng.normal(0, 1e-3), di=rng.normal(0, 5e-4),
                                draan=rng.normal(0, 5e-4), y_m=rng.normal(0, 3e3), da=rng.normal(0, 30)))
        rel = nav.relative_at(0)
        step = list(KeepStep)[k % 4]
        outcomes = []
        for bounds in (True, False):
            if not bounds:
                monkeypatch.setattr(keeping, "horizon_lower_bound_m", lambda *a: -math.inf)
                monkeypatch.setattr(keeping, "min_range_lower_bound_m", lambda *a: -math.inf)
            g = _guidance(nav)
            g.step = step
            it = g.intent(rel, 0)
            outcomes.append((it, g.drain_events(), g.step, g.n_guard, g.n_resets,
                             None if g.transfer is None else g.transfer.state))
        monkeypatch.undo()
        assert outcomes[0] == outcomes[1]


def _suspect(fc, t):
    """The thruster suspect, its next probe a week away: nothing may be planned (may_plan False)."""
    fc.health.suspect = True
    fc.health.probe_burn = None
    fc.health.probe_ns = t + 7 * 86400 * S
    assert not fc.health.may_plan(t)


def test_a_suspect_thruster_still_tries_the_collision_avoidance_firing():
    from interfaces.messages import EventMsg, ThrustCommandMsg

    fc, ep = _controller({"enabled": True})
    t = ep + 60 * 86400 * S
    _enter_circumnavigation(fc, t)
    _suspect(fc, t)
    _inputs(fc, ep, t, y_m=200.0)
    outs = fc.update(t)
    ids = [m.event_id for m in outs if isinstance(m, EventMsg)]
    assert "collision_risk" in ids and "avoidance_while_suspect" in ids
    cmd = [m for m in outs if isinstance(m, ThrustCommandMsg)]
    assert len(cmd) == 1 and cmd[0].block == "keeping" and cmd[0].axis == "S" and cmd[0].sign == -1
    assert fc.health.probe_burn == cmd[0].burn_id          # the attempt is the thruster's probe


def test_a_suspect_thruster_plans_nothing_on_a_safe_ellipse():
    from interfaces.messages import ThrustCommandMsg

    fc, ep = _controller({"enabled": True})
    t = ep + 60 * 86400 * S
    _enter_circumnavigation(fc, t)
    _suspect(fc, t)
    _inputs(fc, ep, t, dex=0.001, di=math.radians(0.02), y_m=3000.0)
    assert not [m for m in fc.update(t) if isinstance(m, ThrustCommandMsg)]
    assert fc.guidance.step is not KeepStep.AVOID
