"""The ground is granted only when due (``wakes_on = ()``, interfaces.component): its promise
is that ``update`` at any other time publishes nothing and changes nothing. Checked here by
its consequence, in a closed loop with the truth and the flight software: the same run with
the ground granted at every step gives the same messages, bit for bit, but for the grants
(which name who answers), the run end (its counts) and the ground's own time requests."""
import pytest

from interfaces.scenario import default_path, parse
from tools.runtime import composition
from tools.runtime.inprocess import run_in_process
from tools.runtime.mcap_io import iter_raw

SCENARIOS = default_path().parent
CASES = {
    "cadence contacts": ("ep_gemini.yaml", "", 1.5),
    "station passes": ("ep_gemini_stations.yaml", "", 1.0),
    # delayed and duplicated uplink frames, an outage and a missed contact: ground wakes at odd times
    "ground faults": ("short_setup.yaml",
                      "faults: [{kind: uplink_errors, delay_probability: 0.6, delay_max_s: 25000.0,\n"
                      "          duplicate_probability: 0.3},\n"
                      "         {kind: ground_outage, start_days: 0.3, duration_days: 0.3},\n"
                      "         {kind: missed_contacts, contacts: [1]}]", 2.0),
}
PROTOCOL = {"epg/sim/clock", "epg/sim/run_end", "epg/time/request/ground"}


def _log(sc, out) -> dict[str, list[bytes]]:
    run_in_process(sc, out)
    by_topic: dict[str, list[bytes]] = {}
    for topic, payload, _, _ in iter_raw(str(out / "log.mcap")):
        by_topic.setdefault(topic, []).append(payload)
    return by_topic


@pytest.mark.parametrize("case", list(CASES))
def test_granting_the_ground_only_when_due_changes_no_message(case, tmp_path, monkeypatch):
    name, extra, days = CASES[case]
    sc = parse((SCENARIOS / name).read_text() + "\n" + extra, name).with_overrides(days=days)
    when_due = _log(sc, tmp_path / "when_due")
    monkeypatch.setattr(composition, "wake_topics", lambda: {p: None for p in composition.PARTICIPANTS})
    every_step = _log(sc, tmp_path / "every_step")
    assert set(when_due) == set(every_step)
    for topic in sorted(set(when_due) - PROTOCOL):
        assert when_due[topic] == every_step[topic], topic
    n_due, n_all = (sum(len(p.split(b"\n")) for p in log["epg/time/request/ground"]) for log in (when_due, every_step))
    assert len(when_due["epg/ground/contact"]) > 3
    assert n_due < n_all / 2, (n_due, n_all)  # it does pay
