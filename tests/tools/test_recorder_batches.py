"""The recorder's batches when a message is missing: a lost message, its late arrival, a duplicate.

Properties from the recorder's contract (tools/runtime/recorder.py): a grant waits for the
messages it counts until MAX_PENDING_GRANTS later grants are in, then is written without the
missing one (the sequence check reports the gap); a message arriving after its grant was written
is still written once, with the log time of the last grant seen (never before its publish time);
a copy of a written message is rejected as a duplicate; every other message keeps its batch
(topic, log time, publish time, sequence, data, order) as in the complete recording.
"""
import json

from mcap.reader import NonSeekingReader

from interfaces import topics
from tools.runtime.mcap_io import REJECTED_TOPIC
from tools.runtime.recorder import MAX_PENDING_GRANTS, Recorder


def _file(path):
    with open(path, "rb") as fh:
        return [(c.topic, m.log_time, m.publish_time, m.sequence, m.data)
                for _, c, m in NonSeekingReader(fh).iter_messages()]


def test_a_lost_message_arriving_late_is_written_once_and_a_copy_is_rejected(default_run, tmp_path):
    msgs = _file(default_run(2.0, "batches"))
    grants = [i for i, m in enumerate(msgs) if m[0] == topics.CLOCK]
    k = next(i for i in range(grants[10], len(msgs)) if msgs[i][0] == topics.GNSS["chaser"])
    missing = msgs[k]
    # it arrives after MAX_PENDING_GRANTS + 5 more grants, when its own grant has been written without it
    arrive = next(g for g in grants if g > k and sum(1 for x in grants if k < x <= g) == MAX_PENDING_GRANTS + 5)
    items = [(m[0], m[4]) for i, m in enumerate(msgs) if i != k]
    at = arrive  # index in items of the message after that grant (one removed before it)
    items.insert(at, (missing[0], missing[4]))
    items.insert(at + 40, (missing[0], missing[4]))      # and a copy, later
    rec = Recorder(str(tmp_path / "l.mcap"), {"scenario_name": "test"}, threaded=False, validate=True)
    for topic, payload in items:
        rec.on_payload(topic, payload)
    check = rec.close()
    assert any(g.startswith(missing[0]) for g in check["sequence_gaps"]) and not check["ok"]
    assert check["rejected"] == {"duplicate seq": 1}
    written = _file(tmp_path / "l.mcap")
    late = [m for m in written if m[0] == missing[0] and m[3] == missing[3]]
    assert len(late) == 1
    last_grant = json.loads(msgs[arrive][4])["t_ns"]   # the last grant in before the late message
    assert late[0][1:] == (max(last_grant, missing[2]),) + missing[2:]
    assert late[0][1] > missing[1]                    # later than its own grant
    rest = [m for m in written if m is not late[0] and m[0] != REJECTED_TOPIC]
    assert rest == [m for i, m in enumerate(msgs) if i != k]
