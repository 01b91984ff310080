"""Flight controller as a component: telecommand answers, stale data, phase entry, firing rules."""
import math

import numpy as np
import pytest

from flight.controller import FlightController
from flight.telecommand import UplinkVerifier
from interfaces.astro.elements import keplerian_to_cartesian
from interfaces.messages import (EventMsg, FlightTelemetryMsg, GnssFixMsg, IlluminationMsg, PhaseChangeMsg,
                                 TelecommandResponseMsg, ThrustCommandMsg, UplinkFrameMsg)
from interfaces.scenario import default_path, load
from interfaces.uplink_frame import PAYLOAD_SCHEMA, encode_payload, pack_frame

S = 1_000_000_000
DAY = 86400 * S
KEY = bytes(range(32))
SIG = {"a_m": 1.0, "ex": 1e-6, "ey": 1e-6, "i_rad": 1e-6, "raan_rad": 1e-6, "u_rad": 1e-6}
A = 6922.5e3
I = math.radians(35.008)


@pytest.fixture
def setup():
    sc = load(default_path())
    data = sc.config  # the typed, validated scenario (interfaces.scenario_config)
    ver = UplinkVerifier(KEY, 64, 3600 * S, key_id="k1")
    fc = FlightController(data, np.random.default_rng(0), verifier=ver)
    fc.reset(sc.epoch_ns)
    fc.on_message(IlluminationMsg(sc.epoch_ns, 1.0, (1.0, 0.0, 0.0), (1.0, 0.0, 0.0)))   # battery stays full
    return fc, sc.epoch_ns


def elements(epoch, t_ns, da=0.0, du=0.0, draan=0.0):
    return {"epoch_t_s": (t_ns - epoch) / S, "a_m": A + da, "ex": 8e-4, "ey": 0.0, "i_rad": I,
            "raan_rad": 0.05 + draan, "u_rad": 1.0 + du, "sigma": SIG, "n_fixes": 170}


def frame(epoch, t_ns, seq, **chaser):
    pl = {"schema": PAYLOAD_SCHEMA, "target": elements(epoch, t_ns), "chaser": elements(epoch, t_ns, **chaser)}
    return UplinkFrameMsg(t_ns, seq, pack_frame(KEY, "k1", seq, t_ns, encode_payload(pl)).hex())


def fix(t_ns, u=0.0):
    r, v = keplerian_to_cartesian(A, 0.0, I, 0.05, 0.0, u)
    return GnssFixMsg(t_ns, "chaser", tuple(np.asarray(r)), tuple(np.asarray(v)), 5.0, 0.05)


def of(outs, cls):
    return [m for m in outs if isinstance(m, cls)]


def test_every_frame_gets_exactly_one_response_and_rejections_an_event(setup):
    fc, ep = setup
    t = ep + 3600 * S
    good = frame(ep, t, 1)
    tampered = UplinkFrameMsg(t, 2, good.frame_hex[:-4] + "0000")
    replay = frame(ep, t, 1)
    garbage = UplinkFrameMsg(t, 3, "zz")
    for m in (good, tampered, replay, garbage):
        fc.on_message(m)
    outs = fc.update(t)
    resp = of(outs, TelecommandResponseMsg)
    assert [r.accepted for r in resp] == [True, False, False, False]
    assert resp[1].reason == "bad_mac" and resp[2].reason == "replay"
    rejected_events = [e for e in of(outs, EventMsg) if e.event_id.startswith("tc_rejected")]
    assert len(rejected_events) == 3
    tm = of(outs, FlightTelemetryMsg)[-1]
    assert tm.n_tc_rejected == 3 and tm.have_uplink


def test_no_firing_and_an_event_when_uplinked_data_is_stale(setup):
    fc, ep = setup
    t0 = ep + 30 * DAY - 3600 * S            # last uplink one hour before commissioning ends
    fc.on_message(frame(ep, t0, 1, da=2650.0, du=-1.6, draan=0.0043))
    fc.update(t0)
    t = t0 + int((fc.stale_limit_s + 60) * S)  # RAAN phase would start, but the data is too old
    for k in range(5):
        fc.on_message(fix(t - (5 - k) * 60 * S))
    outs = fc.update(t)
    assert not of(outs, ThrustCommandMsg)
    assert any(e.event_id == "firing_inhibited_stale_data" for e in of(outs, EventMsg))
    # commissioning cannot even end without fresh data
    assert not of(outs, PhaseChangeMsg)
    tm = fc._telemetry(t)
    assert tm.firing_inhibited


def _raan_ready(fc, ep):
    """Feed the controller, 30 days after the epoch, a sunlit sample, a fresh fix and an uplink of a chaser
    2.65 km high; returns that time (ns)."""
    t = ep + 30 * DAY
    fc.on_message(IlluminationMsg(t - 60 * S, 1.0, (1.0, 0.0, 0.0), (1.0, 0.0, 0.0)))
    fc.on_message(fix(t - 60 * S))
    fc.on_message(frame(ep, t - 600 * S, 1, da=2650.0, du=-1.64, draan=0.0043))
    return t


def test_raan_phase_starts_after_commissioning_and_lowers_a_higher_chaser(setup):
    fc, ep = setup
    t = _raan_ready(fc, ep)
    outs = fc.update(t)
    ph = of(outs, PhaseChangeMsg)
    assert ph and ph[0].to_phase == "raan" and ph[0].reason
    cmd = of(outs, ThrustCommandMsg)
    assert len(cmd) == 1
    c = cmd[0]
    assert c.axis == "S" and c.sign == -1 and c.block == "raan_cor"
    assert 0 < (c.stop_ns - c.start_ns) <= 900 * S and c.start_ns >= t
    assert (c.stop_ns - c.start_ns) % S == 0


def test_second_firing_waits_one_full_orbit_after_the_first(setup):
    fc, ep = setup
    t = _raan_ready(fc, ep)
    first = of(fc.update(t), ThrustCommandMsg)[0]
    from interfaces.messages import ThrusterEventMsg

    fc.on_message(ThrusterEventMsg(first.start_ns, first.burn_id, "started", "", 0.0, 0.27, 4.0))
    dur = (first.stop_ns - first.start_ns) / S
    fc.on_message(ThrusterEventMsg(first.stop_ns, first.burn_id, "stopped", "", 0.0015 * dur, 0.27, 3.999))
    second = []
    t = first.stop_ns + 60 * S
    for _ in range(20):
        fc.on_message(fix(t - 60 * S, u=0.0))
        second += of(fc.update(t), ThrustCommandMsg)
        if second:
            break
        t = fc.next_wakeup_ns()
    assert second
    period_s = 2 * math.pi * math.sqrt(A ** 3 / 3.986004415e14)
    assert (second[0].start_ns - first.stop_ns) / S >= period_s


def _stop(fc, cmd, dv_m_s):
    """The thruster's started/stopped events of a command, the stop reporting ``dv_m_s``."""
    from interfaces.messages import ThrusterEventMsg

    fc.on_message(ThrusterEventMsg(cmd.start_ns, cmd.burn_id, "started", "", 0.0, 0.27, 4.0))
    fc.on_message(ThrusterEventMsg(cmd.stop_ns, cmd.burn_id, "stopped", "", dv_m_s, 0.27, 4.0))


def _next_command(fc, t):
    for _ in range(30):
        fc.on_message(fix(t - 60 * S, u=0.0))
        cmd = of(fc.update(t), ThrustCommandMsg)
        if cmd:
            return cmd[0]
        t = fc.next_wakeup_ns()
    raise AssertionError("no second command")


def test_a_misfire_is_booked_as_nothing_raises_an_event_and_still_counts_as_a_firing(setup):
    """Zero delta-v reported: no burn in the onboard state, no delta-v used, an event; the
    series plans the same firing again (Delta a did not move), one charging orbit later."""
    fc, ep = setup
    t = _raan_ready(fc, ep)
    first = of(fc.update(t), ThrustCommandMsg)[0]
    da_before = fc.nav.relative_at(first.stop_ns).da_m
    _stop(fc, first, 0.0)
    outs = fc.update(first.stop_ns + 60 * S)
    ev = [e for e in of(outs, EventMsg) if e.event_id == "burn_no_effect"]
    assert len(ev) == 1 and ev[0].severity == "warning"
    assert fc.nav.burns == [] and fc.dv_used_m_s == 0.0 and fc.n_burns == 0
    assert fc.nav.relative_at(first.stop_ns).da_m == da_before
    tm = of(outs, FlightTelemetryMsg)[-1]
    assert tm.n_burns == 0 and tm.n_burns_ineffective == 1 and not tm.thruster_suspect
    second = _next_command(fc, first.stop_ns + 60 * S)
    period_s = 2 * math.pi * math.sqrt(A ** 3 / 3.986004415e14)
    assert (second.start_ns - first.stop_ns) / S >= period_s                # the charging rule counts it
    assert (second.axis, second.sign, second.block) == (first.axis, first.sign, first.block)
    assert second.stop_ns - second.start_ns == first.stop_ns - first.start_ns


def _uplink_after(fc, ep, t_epoch, seq, chaser_rel):
    """An uplink at ``t_epoch`` (arc clear of any firing) whose chaser is the target plus ``chaser_rel``
    = (da, dex, dey, di, draan, du)."""
    tgt = elements(ep, t_epoch)
    ch = dict(tgt)
    for k, d in zip(("a_m", "ex", "ey", "i_rad", "raan_rad", "u_rad"), chaser_rel):
        ch[k] = tgt[k] + d
    pl = {"schema": PAYLOAD_SCHEMA, "target": tgt, "chaser": ch}
    t = t_epoch + 60 * S
    fc.on_message(UplinkFrameMsg(t, seq, pack_frame(KEY, "k1", seq, t, encode_payload(pl)).hex()))
    return of(fc.update(t), EventMsg)


@pytest.mark.parametrize("flew", [True, False])
def test_the_orbit_judges_a_firing_the_thruster_reported_as_flown(setup, flew):
    """The thruster reports the full delta-v; the next clean uplink either shows the booked change
    (the onboard prediction: eta = 1) or none at all (the elements before the firing: eta = 0)."""
    fc, ep = setup
    t = _raan_ready(fc, ep)
    first = of(fc.update(t), ThrustCommandMsg)[0]
    before = fc.nav.relative_at(first.start_ns)
    _stop(fc, first, 0.0015 * (first.stop_ns - first.start_ns) / S)
    fc.update(first.stop_ns + 60 * S)
    assert len(fc.nav.burns) == 1 and fc.n_burns == 1
    t_epoch = first.stop_ns + 4 * 3600 * S                 # the fit arc (170 fixes) starts after the stop
    rel = fc.nav.relative_at(t_epoch) if flew else before
    d = (rel.da_m, rel.dex, rel.dey, rel.di_rad, rel.draan_rad, rel.du_rad)
    evs = _uplink_after(fc, ep, t_epoch, 2, d)
    ids = [e.event_id for e in evs]
    if flew:
        assert "burn_checked" in ids and "burn_ineffective" not in ids
    else:
        (bad,) = [e for e in evs if e.event_id == "burn_ineffective"]
        assert "orbit" in bad.text and fc.health.n_ineffective == 1

@pytest.mark.parametrize("why", ["stale_data", "no_gnss"])
def test_a_commanded_firing_is_withdrawn_when_its_inputs_go_stale_before_it_starts(setup, why):
    """Commanded on inputs 30 s from going stale: the controller wakes when they do, sends a
    ThrustCancelMsg and an event, and frees the scheduler and battery bookings on the
    thruster's 'cancelled'; no new command while the inputs stay stale."""
    from interfaces.messages import ThrustCancelMsg, ThrusterEventMsg

    fc, ep = setup
    t = ep + 30 * DAY
    t_up = t - int((fc.stale_limit_s - 30) * S) if why == "stale_data" else t - 600 * S
    fc.on_message(frame(ep, t_up, 1, da=2650.0, du=-1.64, draan=0.0043))
    fc.update(t_up)
    t_fix = t - 60 * S if why == "stale_data" else t - int((fc.gnss_stale_s - 30) * S)
    fc.on_message(IlluminationMsg(t - 60 * S, 1.0, (1.0, 0.0, 0.0), (1.0, 0.0, 0.0)))
    fc.on_message(fix(t_fix))
    (cmd,) = of(fc.update(t), ThrustCommandMsg)
    assert cmd.start_ns > t + 30 * S and fc.battery.firings and fc.sched.pending is not None
    wake = fc.next_wakeup_ns()
    assert t + 30 * S < wake <= t + 31 * S < cmd.start_ns      # the moment the inputs go stale
    outs = fc.update(wake)
    (cancel,) = of(outs, ThrustCancelMsg)
    assert (cancel.burn_id, cancel.reason) == (cmd.burn_id, why)
    assert [e for e in of(outs, EventMsg) if e.event_id == f"burn_cancelled_{why}"]
    assert not of(fc.update(wake + 60 * S), ThrustCancelMsg)      # sent once
    fc.on_message(ThrusterEventMsg(wake, cmd.burn_id, "cancelled", why, 0.0, 0.27, 4.0))
    outs = fc.update(wake + 120 * S)
    assert not fc.commanded and not fc.battery.firings and fc.sched.pending is None
    assert not of(outs, ThrustCommandMsg)
    assert fc.n_burns == 0 and fc.dv_used_m_s == 0.0
