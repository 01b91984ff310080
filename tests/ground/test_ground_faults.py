"""Ground-side faults (issue 11) in a closed loop with the truth and the flight software (in-process, 1 day)."""
import numpy as np
import pytest

from ground.contacts import cadence_contacts
from interfaces.scenario import default_path, parse
from tools.runtime import composition
from tools.runtime.inprocess import run_in_process
from tools.runtime.mcap_io import read_messages

SHORT_TEXT = (default_path().parent / "short_setup.yaml").read_text()


def _run(tmp_path_factory, extra: str, days: float = 1.0):
    sc = parse(SHORT_TEXT + "\n" + extra, "short+faults.yaml").with_overrides(days=days)
    out = tmp_path_factory.mktemp("gf")
    run_in_process(sc, out)
    log: dict = {}
    for topic, msg, _ in read_messages(str(out / "log.mcap")):
        log.setdefault(topic, []).append(msg)
    return sc, log


def _schedule(sc):
    c = sc.data["ground"]["contacts"]
    return cadence_contacts(sc.epoch_ns, sc.end_ns, 60.0 * c["mean_interval_min"], 60.0 * c["jitter_min"],
                            60.0 * c["duration_min"], composition.rng_for(sc.seed, "ground"))


def _injected(log):
    return [m for m in log.get("epg/ground/event", []) if m.event_id == "fault_injected"]


def test_ground_outage_and_missed_contacts(tmp_path_factory):
    sc, log = _run(tmp_path_factory, "faults: [{kind: ground_outage, start_days: 0.3, duration_days: 0.3},\n"
                                     "         {kind: missed_contacts, contacts: [1]}]")
    a, b = sc.epoch_ns + int(0.3 * 86400e9), sc.epoch_ns + int(0.6 * 86400e9)
    plan = _schedule(sc)
    missed = {k for k, c in enumerate(plan) if a <= c.start_ns < b} | {1}
    got = [c.t_ns for c in log["epg/ground/contact"]]
    assert got == [c.start_ns for k, c in enumerate(plan) if k not in missed]
    assert len(_injected(log)) == len(missed)
    # the fixes stored on board during the outage come down at the first contact after it
    first_after = next(d for d in log["epg/ground/downlink/chaser"] if d.t_ns >= b)
    assert first_after.first_fix_ns < a


def test_bit_flips_are_rejected_and_duplicates_refused_as_replays(tmp_path_factory):
    sc, log = _run(tmp_path_factory, "faults: [{kind: uplink_errors, bitflip_probability: 0.5, duplicate_probability: 0.5}]")
    events = _injected(log)
    flipped = {int(m.text.split()[2].rstrip(":")) for m in events if "flipped" in m.text}
    duplicated = {int(m.text.split()[2].rstrip(":")) for m in events if "duplicated" in m.text}
    assert flipped and duplicated                           # seed 1 draws both in a day (24 x 2 draws at 0.5)
    frames = log["epg/ground/uplink"]
    seqs = [f.frame_seq for f in frames]
    assert sorted(s for s in set(seqs) if seqs.count(s) == 2) == sorted(duplicated)
    responses = log["epg/flight/tc_response"]
    assert len(responses) == len(frames)
    by_seq: dict = {}
    for r in responses:
        by_seq.setdefault(r.frame_seq, []).append(r.accepted)
    for seq, acc in by_seq.items():
        if seq in flipped:
            assert not any(acc), seq                        # HMAC (or header) check fails
        else:
            assert acc[0] and not any(acc[1:]), seq         # the copy is a replay


def test_dropped_uplinks_stop_the_firing(tmp_path_factory):
    sc, log = _run(tmp_path_factory, "faults: [{kind: uplink_errors, drop_probability: 1.0}]")
    assert "epg/ground/uplink" not in log and "epg/flight/thrust" not in log
    assert len(_injected(log)) == len(log["epg/ground/contact"])
    ev = [m.event_id for m in log["epg/flight/event"]]
    assert "firing_inhibited_stale_data" in ev
    tm = log["epg/flight/telemetry"][-1]
    assert tm.firing_inhibited and not tm.have_uplink
    assert np.isfinite(tm.soc) and pytest.approx(1.0, abs=0.3) == tm.soc


def test_contact_jitter_moves_each_cadence_contact_by_its_own_draw():
    from interfaces import faults as F

    sc = parse(SHORT_TEXT + "\ndispersions: {per_contact: {ground.contact_start_sigma_s: 60.0}}", "j.yaml")
    ground = composition.build_participant("ground", sc, key=bytes(32))
    nominal = _schedule(sc)
    shift = F.contact_shift_s(sc.seed, np.arange(len(nominal)), 60.0)
    assert [c.start_ns for c in ground.cadence] == [c.start_ns + round(s * 1e9) for c, s in zip(nominal, shift)]
    assert all(g.end_ns - g.start_ns == c.end_ns - c.start_ns for g, c in zip(ground.cadence, nominal))
    assert 0 < np.abs(shift).max() <= 180.0
    again = composition.build_participant("ground", sc.with_overrides(seed=sc.seed), key=bytes(32))
    assert again.cadence == ground.cadence                                   # seeded


def test_delayed_frames_are_used_if_still_valid_and_refused_loudly_if_not(tmp_path_factory):
    """Frames delayed up to 7 h, uplink max age 100 min: a late frame is accepted when it is younger than the max
    age and no newer frame came first; otherwise rejected as stale or as a replay, with an event."""
    sc, log = _run(tmp_path_factory, "ground: {uplink: {max_age_s: 6000.0}}\n"
                                     "faults: [{kind: uplink_errors, delay_probability: 0.6, delay_max_s: 25000.0}]",
                   days=2.0)
    delayed = {int(m.text.split()[2].rstrip(":")): (m.t_ns, float(m.text.split("by ")[1].split()[0]))
               for m in _injected(log) if "delayed" in m.text}
    frames = log["epg/ground/uplink"]
    responses = {r.frame_seq: r for r in log["epg/flight/tc_response"]}
    assert len(responses) == len(frames) == len({f.frame_seq for f in frames})
    outcome = {"late_ok": 0, "stale": 0, "replay": 0}
    newest = 0
    for f in sorted(frames, key=lambda f: (f.t_ns, f.frame_seq)):
        r = responses[f.frame_seq]
        if f.frame_seq not in delayed:
            assert r.accepted, f.frame_seq
        else:
            t_built, d_s = delayed[f.frame_seq]
            assert f.t_ns - t_built == pytest.approx(d_s * 1e9, abs=0.06e9)      # sent d later
            if f.frame_seq < newest:
                assert (r.accepted, r.reason) == (False, "replay")
                outcome["replay"] += 1
            elif d_s > 6000.0:
                assert (r.accepted, r.reason) == (False, "stale")
                outcome["stale"] += 1
            else:
                assert r.accepted
                outcome["late_ok"] += 1
        if r.accepted:
            newest = max(newest, f.frame_seq)
    assert all(outcome.values()), outcome                       # seed 1 has each case in two days
    ev = [m.event_id for m in log["epg/flight/event"]]
    assert ev.count("tc_rejected_stale") == outcome["stale"] and ev.count("tc_rejected_replay") == outcome["replay"]


def test_contact_jitter_in_stations_mode_is_reported_not_applied():
    sc = parse(SHORT_TEXT + "\nground: {contacts: {mode: stations}}\n"
               "dispersions: {per_contact: {ground.contact_start_sigma_s: 60.0}}", "j.yaml")
    out = composition.build_participant("ground", sc, key=bytes(32)).update(sc.epoch_ns)
    assert [m.severity for m in out if getattr(m, "event_id", "") == "dispersion_not_applied"] == ["warning"]
