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
