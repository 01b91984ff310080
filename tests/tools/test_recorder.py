"""tools.runtime.recorder and the MCAP conventions of tools.runtime.mcap_io.

The reference log is an in-process run (same messages as over zenoh, see
tests/integration/test_sil_backbone.py). The properties checked come from the MCAP
specification (publish_time <= log_time, valid files after damage), from the time protocol
(a message is delivered by the first grant whose counts include it) and from the channels'
own JSON Schemas, never from numbers of our own output.
"""
import hashlib
import json
import pathlib
import random
import shutil
import subprocess

import pytest
from mcap.reader import NonSeekingReader, make_reader

from interfaces import codec, topics
from interfaces.scenario import default_path, load
from tools.runtime.mcap_io import CHUNK_SPAN_NS, REJECTED_SCHEMA, REJECTED_TOPIC, read_metadata, salvage
from tools.runtime.recorder import Recorder, describe_mismatch

KEY_HEX = "6a" * 32


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    from tools.runtime.inprocess import run_in_process

    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("EPG_UPLINK_KEY", KEY_HEX)
        out = tmp_path_factory.mktemp("rec")
        facts = run_in_process(load(default_path()).with_overrides(days=1.0), out, ["pytest"])
    assert facts["count_check"]["ok"]
    return str(out / "log.mcap")


def file_order(path):
    """(topic, log_time, publish_time, sequence, data) of every message, in file order."""
    with open(path, "rb") as fh:
        return [(c.topic, m.log_time, m.publish_time, m.sequence, m.data)
                for _, c, m in NonSeekingReader(fh).iter_messages()]


def _chunks(path):
    with open(path, "rb") as fh:
        return make_reader(fh).get_summary().statistics.chunk_count


def _record(path, items, threaded=False, validate=True):
    rec = Recorder(str(path), {"scenario_name": "test"}, threaded=threaded, validate=validate)
    for topic, payload in items:
        rec.on_payload(topic, payload)
    return rec


def test_publish_time_is_the_sending_time_and_log_time_the_delivering_grant(log):
    msgs = file_order(log)
    # Delivery times from the protocol alone: the first grant (or RunEnd) whose counts include the message.
    triggers = [codec.decode(t, d)[0] for t, _, _, _, d in msgs if t in (topics.CLOCK, topics.RUN_END)]
    triggers.sort(key=lambda g: (g.t_ns, sum(g.published.values())))
    n_checked = 0
    for topic, log_ns, pub_ns, seq, data in msgs:
        head = json.loads(data)
        assert pub_ns == head["pub_ns"] and seq == head["seq"]
        assert head["t_ns"] <= pub_ns <= log_ns  # data time <= sent <= received
        delivered = next(g.t_ns for g in triggers if g.published.get(topic, 0) > seq)
        assert log_ns == delivered, (topic, seq)
        n_checked += 1
    assert n_checked > 4000


def test_the_file_does_not_depend_on_arrival_order(log, tmp_path):
    """Zenoh interleaves publishers freely; the written file must not show it."""
    msgs = file_order(log)
    rng = random.Random(3)
    items = [(t, d) for t, _, _, _, d in msgs]
    # Shuffle within windows of 40 messages, grants keeping their relative order (one publisher, FIFO).
    shuffled = []
    for i in range(0, len(items), 40):
        w = items[i:i + 40]
        trig = [x for x in w if x[0] in (topics.CLOCK, topics.RUN_END)]
        rest = [x for x in w if x[0] not in (topics.CLOCK, topics.RUN_END)]
        rng.shuffle(rest)
        slots = sorted(rng.sample(range(len(w)), len(trig)))
        merged, ti, ri = [], 0, 0
        for k in range(len(w)):
            if ti < len(trig) and k == slots[ti]:
                merged.append(trig[ti])
                ti += 1
            else:
                merged.append(rest[ri])
                ri += 1
        shuffled += merged
    assert shuffled != items
    rec = _record(tmp_path / "s.mcap", shuffled)
    assert rec.close()["ok"]
    assert file_order(tmp_path / "s.mcap") == msgs
    assert _chunks(tmp_path / "s.mcap") == _chunks(log)


def test_bad_messages_go_to_the_rejected_channel_and_every_good_one_is_kept(log, tmp_path):
    jsonschema = pytest.importorskip("jsonschema")
    msgs = file_order(log)
    good = [(t, d) for t, _, _, _, d in msgs]
    fix = next(d for t, d in good if t == topics.GNSS["chaser"])
    bad = [(topics.CLOCK, b"\x00\xffjunk"), (topics.UPLINK, b"\x00\xffjunk"), ("epg/evil/topic", fix),
           (topics.GNSS["chaser"], fix), (topics.CLOCK, b'{"seq":999,"pub_ns":1,"t_ns":1}'),
           (REJECTED_TOPIC, b"{}"), (topics.RUN_END, b"[]")]
    items = list(good)
    for k, b in enumerate(bad):  # spread over the run
        items.insert(200 + 300 * k, b)
    rec = _record(tmp_path / "r.mcap", items)
    check = rec.close()
    assert check["ok"] and check["run_end_status"] == "completed"
    assert sum(check["rejected"].values()) == len(bad)
    written = file_order(tmp_path / "r.mcap")
    assert [m for m in written if m[0] != REJECTED_TOPIC] == msgs
    rejected = [json.loads(m[4]) for m in written if m[0] == REJECTED_TOPIC]
    assert [(r["topic"], r["size_bytes"], r["sha256"]) for r in rejected] == \
        [(t, len(b), hashlib.sha256(b).hexdigest()) for t, b in bad]
    reasons = [r["reason"] for r in rejected]
    assert reasons[2] == "unknown topic" and reasons[3].startswith("duplicate seq")
    for r in rejected:
        jsonschema.validate(r, REJECTED_SCHEMA)
    with open(tmp_path / "r.mcap", "rb") as fh:
        make_reader(fh).get_summary()  # a valid, finished file


def test_a_threaded_recorder_survives_junk_too(log, tmp_path):
    items = [(t, d) for t, _, _, _, d in file_order(log)]
    items.insert(50, (topics.CLOCK, b"\x00\xffjunk"))
    items.insert(60, (topics.CLOCK, memoryview(b"not bytes either")))
    rec = _record(tmp_path / "t.mcap", items, threaded=True)
    check = rec.close()
    assert check["ok"] and sum(check["rejected"].values()) == 2


def test_sampled_messages_validate_against_their_channel_schemas(log):
    jsonschema = pytest.importorskip("jsonschema")
    with open(log, "rb") as fh:
        summary = make_reader(fh).get_summary()
    validators = {cid: jsonschema.validators.validator_for(json.loads(summary.schemas[c.schema_id].data))(
        json.loads(summary.schemas[c.schema_id].data)) for cid, c in summary.channels.items()}
    seen: dict[int, int] = {}
    n = 0
    with open(log, "rb") as fh:
        for _, channel, message in make_reader(fh).iter_messages():
            k = seen[channel.id] = seen.get(channel.id, 0) + 1
            if k <= 20 or k % 3 == 0:
                validators[channel.id].validate(json.loads(message.data))
                n += 1
    assert set(seen) == set(summary.channels) and n > 1000


def test_a_killed_recorder_loses_at_most_the_last_hour_and_the_grant_in_progress(log, tmp_path):
    """The file of a recorder that never closes (SIGKILL) holds every finished chunk; a chunk ends
    at the first grant :data:`CHUNK_SPAN_NS` after its first message, so what is lost (the open
    chunk and the messages waiting for their grant) spans at most that and one grant interval."""
    msgs = file_order(log)
    items = [(t, d) for t, _, _, _, d in msgs][: len(msgs) // 2]
    rec = _record(tmp_path / "k.mcap", items)
    shutil.copy(tmp_path / "k.mcap", tmp_path / "killed.mcap")  # what a SIGKILL leaves on disk
    rec.close()
    r = salvage(str(tmp_path / "killed.mcap"), str(tmp_path / "saved.mcap"))
    kept = r["messages"]
    assert not r["complete"] and 0 < kept < len(items)
    assert file_order(tmp_path / "saved.mcap") == msgs[:kept]
    times = sorted({m[1] for m in msgs})   # the delivering grants' times
    longest_grant_gap = max(b - a for a, b in zip(times, times[1:]))
    lost = msgs[kept:len(items)]
    assert lost[-1][1] - lost[0][1] < CHUNK_SPAN_NS + longest_grant_gap
    assert msgs[kept][1] > msgs[kept - 1][1]   # whole grants: the file ends where a grant's messages end
    assert read_metadata(str(tmp_path / "saved.mcap"))["manifest"]["scenario_name"] == "test"


@pytest.mark.parametrize("cut", ["half", "footer", "summary"])
def test_a_cut_log_is_salvaged_not_rejected(log, tmp_path, cut):
    data = pathlib.Path(log).read_bytes()
    with open(log, "rb") as fh:
        summary_start = make_reader(fh).get_summary() and _summary_start(data)
    end = {"half": len(data) // 2, "footer": len(data) - 20, "summary": summary_start + 10}[cut]
    (tmp_path / "cut.mcap").write_bytes(data[:end])
    r = salvage(str(tmp_path / "cut.mcap"), str(tmp_path / "out.mcap"))
    msgs = file_order(log)
    got = file_order(tmp_path / "out.mcap")
    assert got == msgs[:len(got)]
    if cut == "half":
        assert 0.4 * len(msgs) < len(got) < 0.6 * len(msgs) and not r["complete"]
    else:  # the data section is whole: every message
        assert len(got) == len(msgs) and r["complete"]


def _summary_start(data: bytes) -> int:
    # Footer: opcode(1) length(8) summary_start(8) summary_offset_start(8) crc(4), then magic(8).
    import struct

    return struct.unpack("<Q", data[-8 - 20:-8 - 12])[0]


def test_pymcap_cli_agrees_on_salvage_and_finds_no_problem(log, tmp_path):
    exe = shutil.which("pymcap-cli")
    if exe is None:
        pytest.skip("pymcap-cli (optional test oracle) is not installed")
    data = pathlib.Path(log).read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) // 2])
    ours = salvage(str(tmp_path / "cut.mcap"), str(tmp_path / "ours.mcap"))
    subprocess.run([exe, "recover", str(tmp_path / "cut.mcap"), "-o", str(tmp_path / "theirs.mcap"), "-f"],
                   capture_output=True, timeout=120)
    theirs = file_order(tmp_path / "theirs.mcap")
    assert 0 < len(theirs) <= ours["messages"]
    for path in (log, tmp_path / "ours.mcap"):
        d = subprocess.run([exe, "doctor", str(path)], capture_output=True, text=True, timeout=120,
                           env={"COLUMNS": "200", "PATH": "/usr/bin:/bin"})
        assert d.returncode == 0 and "passed MCAP doctor checks" in d.stdout, d.stdout[-2000:]
        assert "PUBLISH_TIME_AFTER_LOG_TIME" not in d.stdout


def _framed(msgs):
    """The messages as nodes send them: what a grant delivers, one frame per topic, then the grant alone."""
    out, batch = [], {}
    for t, _, _, _, d in msgs:
        if t in (topics.CLOCK, topics.RUN_END):
            out += [(topic, codec.join_frame(ps)) for topic, ps in batch.items()] + [(t, d)]
            batch = {}
        else:
            batch.setdefault(t, []).append(d)
    return out + [(topic, codec.join_frame(ps)) for topic, ps in batch.items()]


@pytest.mark.parametrize("threaded", [False, True])
def test_frames_are_recorded_as_their_messages_the_same_file(log, tmp_path, threaded):
    msgs = file_order(log)
    frames = _framed(msgs)
    assert len(frames) < len(msgs) / 2
    check = _record(tmp_path / "f.mcap", frames, threaded=threaded).close()
    assert check["ok"] and check["rejected"] == {}
    assert file_order(tmp_path / "f.mcap") == msgs


def test_forged_frames_are_rejected_whole_or_line_by_line_and_every_good_message_is_kept(log, tmp_path):
    msgs = file_order(log)
    fixes = [d for t, _, _, _, d in msgs if t == topics.GNSS["chaser"]][:3]
    mixed = codec.join_frame([fixes[1], fixes[0]])                 # seqs going back: rejected whole
    twice = codec.join_frame([fixes[2], fixes[2]])                 # a seq twice: rejected whole
    bad_line = codec.join_frame([fixes[0], b"\x00\xffjunk"])       # the junk line alone (and a duplicate)
    huge = codec.join_frame([fixes[0], b" " * codec.MAX_FRAME_BYTES])  # over the bound: rejected whole
    items = _framed(msgs)
    for k, f in enumerate((mixed, twice, bad_line, huge)):  # (after the fixes' own frame)
        items.insert(100 + 50 * k, (topics.GNSS["chaser"], f))
    assert items.index((topics.GNSS["chaser"], mixed)) > next(
        k for k, (t, f) in enumerate(items) if t == topics.GNSS["chaser"] and fixes[2] in f)
    check = _record(tmp_path / "x.mcap", items).close()
    assert check["ok"]
    written = file_order(tmp_path / "x.mcap")
    assert [m for m in written if m[0] != REJECTED_TOPIC] == msgs
    rejected = [json.loads(m[4]) for m in written if m[0] == REJECTED_TOPIC]
    assert [(r["size_bytes"], r["sha256"]) for r in rejected] == [
        (len(b), hashlib.sha256(b).hexdigest()) for b in (mixed, twice, fixes[0], b"\x00\xffjunk", huge)]
    assert check["rejected"] == {"bad frame": 3, "duplicate seq": 1, "does not decode": 1}


def test_the_log_is_the_same_whether_messages_travel_in_frames_or_one_by_one(log, tmp_path, monkeypatch):
    """The log of a run over a bus carrying one message per publication (the bus before frames)
    is the framed run's log, message for message: topics, times, order, sequence and bytes."""
    from tools.runtime.inprocess import run_in_process

    monkeypatch.setattr(codec, "frames", lambda payloads: iter(payloads))
    monkeypatch.setenv("EPG_UPLINK_KEY", KEY_HEX)
    facts = run_in_process(load(default_path()).with_overrides(days=1.0), tmp_path, ["pytest"])
    assert facts["count_check"]["ok"]
    assert file_order(tmp_path / "log.mcap") == file_order(log)


def _lines_alone(items):
    """Every frame's lines as publications of their own (the bus before frames)."""
    return [(t, line) for t, f in items for line in codec.split_frame(f)]


@pytest.mark.parametrize("validate", [False, True])
def test_frames_whose_seqs_increase_are_recorded_as_their_lines_one_by_one_whatever_the_junk(
        log, tmp_path, validate):
    """A frame is recorded exactly as its lines published alone (module docstring), also when its
    lines arrive out of order, twice, with junk among them or with a time too long to be an
    integer: the same messages, the same rejections (reason, size, SHA-256) in the same order."""
    rng = random.Random(7)
    items = [it for it in _framed(file_order(log))]
    for k in rng.sample(range(len(items)), 40):  # re-send a frame later (its lines are duplicates then)
        items.insert(min(len(items), k + rng.randint(1, 30)), items[k])
    out, grant = [], None
    for topic, f in items:
        lines = codec.split_frame(f)
        roll = rng.random()
        if topic == topics.CLOCK and (grant or roll < 0.1):  # two grants in one frame (triggers decode)
            if grant:  # (unless a re-sent grant comes second: that frame would be refused whole)
                pair = [grant, f] if codec.decode(topic, grant)[1] < codec.decode(topic, f)[1] else [grant]
                out += [(topic, codec.join_frame(pair))] + ([] if len(pair) == 2 else [(topic, f)])
            grant = None if grant else f
        elif len(lines) > 1 and roll < 0.02:  # a frame on a topic no one knows
            out += [("epg/evil/topic", f), (topic, f)]
        elif len(lines) > 3 and roll < 0.04:  # as many messages as lines, not one a line: line by line
            cut = lines[0].index(b",") + 1
            spread = [lines[0][:cut], lines[0][cut:], lines[1] + b" " + lines[2]] + lines[3:]
            out += [(topic, b"\n".join(spread)), (topic, f)]
        elif len(lines) > 1 and roll < 0.05:  # an envelope right, a body wrong: undecodable if decoded
            bad = lines[1][:-1] + b',"extra":1}'
            out += [(topic, codec.join_frame(lines[:1] + [bad] + lines[2:])), (topic, f)]
        elif len(lines) > 3 and roll < 0.2:  # the second half first: out of order, each half increasing
            h = len(lines) // 2
            out += [(topic, codec.join_frame(lines[h:])), (topic, codec.join_frame(lines[:h] if roll < 0.1 else lines))]
        elif len(lines) > 1 and roll < 0.3:  # junk between lines (no envelope, or one cut short)
            junk = rng.choice([b"\x00\xffjunk", b'{"seq":', b"", b'{"seq":-1,"pub_ns":1}'])
            out.append((topic, codec.join_frame(lines[:1] + [junk] + lines[1:])))
        elif len(lines) > 1 and roll < 0.35:  # a publish time too long for an integer: that line alone
            bad = lines[1].replace(b'"pub_ns":', b'"pub_ns":' + b"9" * 5000, 1)
            out += [(topic, codec.join_frame(lines[:1] + [bad] + lines[2:])), (topic, f)]  # then the genuine
        elif len(lines) > 2 and roll < 0.4:  # a line missing (seqs increase, with a gap), then the genuine
            out += [(topic, codec.join_frame(lines[:1] + lines[2:])), (topic, f)]
        else:
            out.append((topic, f))
    assert sum(codec.frame_len(f) > 1 for _, f in out) > 100
    framed = _record(tmp_path / "framed.mcap", out, validate=validate)
    alone = _record(tmp_path / "alone.mcap", _lines_alone(out), validate=validate)
    c1, c2 = framed.close(), alone.close()
    assert c1["ok"], describe_mismatch(c1)
    assert c1["rejected"] == c2["rejected"] and sum(c1["rejected"].values()) > 300, (c1["rejected"], c2["rejected"])
    assert file_order(tmp_path / "framed.mcap") == file_order(tmp_path / "alone.mcap")


@pytest.mark.parametrize("validate", [False, True])
def test_a_frame_whose_seqs_do_not_increase_is_rejected_whole_before_any_line_is_kept(log, tmp_path, validate):
    """Seqs read from each line's start, also of a line whose envelope is cut short after its seq;
    one rejection for the frame (none for its lines), and its good lines come in later unharmed."""
    msgs = file_order(log)
    fixes = [d for t, _, _, _, d in msgs if t == topics.GNSS["chaser"]][:3]
    s0 = fixes[0].split(b",", 1)[0] + b","          # '{"seq":0,'
    frames = [codec.join_frame([fixes[1], s0 + b'"garbage"}']),          # 1 then 0 (cut short): whole
              codec.join_frame([fixes[0], fixes[1], fixes[1]]),        # a seq twice: whole
              codec.join_frame([fixes[0], b'{"seq":' + b"1" * 5000 + b","])]  # a seq no integer: whole
    items = _framed(msgs)
    first = next(k for k, (t, _) in enumerate(items) if t == topics.GNSS["chaser"])
    for f in reversed(frames):   # before the fixes' own frame: nothing of them is held yet
        items.insert(first, (topics.GNSS["chaser"], f))
    check = _record(tmp_path / "w.mcap", items, validate=validate).close()
    assert check["ok"] and check["rejected"] == {"bad frame": 3}
    written = file_order(tmp_path / "w.mcap")
    assert [m for m in written if m[0] != REJECTED_TOPIC] == msgs
    rejected = [json.loads(m[4]) for m in written if m[0] == REJECTED_TOPIC]
    assert [(r["size_bytes"], r["sha256"]) for r in rejected] == [(len(f), hashlib.sha256(f).hexdigest()) for f in frames]
    assert [r["reason"] for r in rejected[:2]] == ["bad frame: 2 messages whose seqs do not increase",
                                                   "bad frame: 3 messages whose seqs do not increase"]
    assert "integer string conversion" in rejected[2]["reason"]
