"""tools.runtime.mcap_io.ChunkedWriter and the recorder's batch path against mcap's own Writer.

The reference is the mcap library: (1) the same calls to ChunkedWriter (at the library's zstd
level 3) and to ``mcap.writer.Writer`` give the same file, byte for byte, across the chunk
rules (size rule inside a grant, flush per grant, metadata between chunks, channels registered
inside an open chunk); (2) the recorder writing real payloads through its batch path, and the
same recorder writing every message through ``mcap.writer.Writer.add_message`` (the writer of
before), give files that mcap's readers, our ``read_log`` and ``read_topic_payloads`` read back
to the same messages (topic, log time, publish time, sequence, data), the same metadata and the
same summary (per-channel counts, start and end times, chunks and their time ranges).
"""
import io
import json

import pytest
from mcap.reader import NonSeekingReader, make_reader
from mcap.writer import CompressionType, Writer

from interfaces import topics
from tools.runtime.mcap_io import CHUNK_SPAN_NS, ChunkedWriter, McapLogWriter, envelope, iter_raw, read_log
from tools.runtime.recorder import CHUNK_CAP_BYTES, Recorder


@pytest.fixture(scope="module")
def log(default_run):
    return default_run(1.0, "mcap_io")


def _payloads(path):
    """(topic, payload, log_time, publish_time) of every message of a log, in file order."""
    with open(path, "rb") as fh:
        return [(c.topic, bytes(m.data), m.log_time, m.publish_time)
                for _, c, m in NonSeekingReader(fh).iter_messages()]


def _drive(w, msgs, flush_per_grant: bool) -> None:
    """One sequence of Writer calls: schemas and channels as topics appear (inside open chunks),
    a flush at (most) log-time changes, metadata at the start, in the middle and at the end."""
    w.start(profile="", library="test")
    w.add_metadata("manifest", {"scenario_name": "test"})
    cids, last = {}, None
    for i, (topic, data, log_ns, pub_ns) in enumerate(msgs):
        if topic not in cids:
            sid = w.register_schema(f"schema {topic}", "jsonschema", json.dumps({"title": topic}).encode())
            cids[topic] = w.register_channel(topic, "json", sid, {"schema_version": "1"})
        if flush_per_grant and last is not None and log_ns != last and i % 7:
            w.flush()
        if i == len(msgs) // 2:
            w.add_metadata("middle", {"i": str(i)})
        w.add_message(cids[topic], log_time=log_ns, data=data, publish_time=pub_ns, sequence=envelope(data)[0])
        last = log_ns
    w.add_metadata("end", {"n": str(len(msgs))})
    w.finish()


@pytest.mark.parametrize("chunk_size,flush_per_grant", [(4096, False), (1 << 20, True), (64 << 20, False)])
def test_same_calls_write_the_mcap_library_s_file_byte_for_byte(log, chunk_size, flush_per_grant):
    msgs = _payloads(log)
    ours, theirs = io.BytesIO(), io.BytesIO()
    _drive(ChunkedWriter(ours, chunk_size, zstd_level=3), msgs, flush_per_grant)
    _drive(Writer(theirs, chunk_size=chunk_size, compression=CompressionType.ZSTD, use_summary_offsets=False),
           msgs, flush_per_grant)
    assert len(msgs) > 4000
    assert ours.getvalue() == theirs.getvalue()


def test_an_empty_file_is_the_library_s_too():
    ours, theirs = io.BytesIO(), io.BytesIO()
    for w in (ChunkedWriter(ours, 1024, zstd_level=3),
              Writer(theirs, chunk_size=1024, compression=CompressionType.ZSTD, use_summary_offsets=False)):
        w.start(profile="", library="test")
        w.register_schema("s", "jsonschema", b"{}")  # a schema and a channel but no message: no chunk
        w.register_channel("t", "json", 1)
        w.finish()
    assert ours.getvalue() == theirs.getvalue()


class _LibraryWriter:
    """ChunkedWriter's calls on mcap's own Writer, as McapLogWriter used it before (the reference)."""

    def __init__(self, fh, chunk_size: int) -> None:
        self._fh = fh
        self._w = Writer(fh, chunk_size=chunk_size, compression=CompressionType.ZSTD, use_summary_offsets=False)
        self.chunk_first_ns = None

    def __getattr__(self, name):
        return getattr(self._w, name)

    def add_message(self, cid, log_ns, payload, pub_ns, seq):
        before = self._fh.tell()
        self._w.add_message(cid, log_time=log_ns, data=payload, publish_time=pub_ns, sequence=seq)
        if self._fh.tell() != before:  # the Writer ended a chunk (size rule) with this message
            self.chunk_first_ns = None
        elif self.chunk_first_ns is None:
            self.chunk_first_ns = log_ns

    def flush(self):
        self._w.flush()
        self.chunk_first_ns = None


class LibraryLogWriter(McapLogWriter):
    """McapLogWriter with every message through ``mcap.writer.Writer.add_message``."""

    def __init__(self, path, manifest, chunk_size):
        super().__init__(path, None, chunk_size)
        self._fh.close()
        self._fh = open(path, "wb")
        self._w = _LibraryWriter(self._fh, chunk_size)
        self._w.start(profile="", library="epgemini")
        self._w.add_metadata("manifest", dict(manifest))

    def write_batch(self, log_ns, entries):
        for pub_ns, _, _, topic, seq, payload in entries:
            self.write(topic, payload, max(log_ns, pub_ns), (seq, pub_ns))
        self.end_batch(log_ns)

    def end_batch(self, now_ns):
        if self._w.chunk_first_ns is not None and now_ns - self._w.chunk_first_ns >= self.chunk_span_ns:
            self._w.flush()


def _read_all(path):
    with open(path, "rb") as fh:
        r = make_reader(fh)
        s = r.get_summary()
        msgs = [(c.topic, m.log_time, m.publish_time, m.sequence, m.data)
                for _, c, m in r.iter_messages(log_time_order=False)]
        meta = {m.name: dict(m.metadata) for m in r.iter_metadata()}
    st = s.statistics
    summary = {
        "counts": {s.channels[cid].topic: n for cid, n in st.channel_message_counts.items()},
        "times": (st.message_start_time, st.message_end_time),
        "n": (st.message_count, st.chunk_count, st.channel_count, st.schema_count, st.metadata_count),
        "chunks": [(ci.message_start_time, ci.message_end_time,
                    sorted(s.channels[cid].topic for cid in ci.message_index_offsets)) for ci in s.chunk_indexes],
        "channels": sorted((c.topic, c.message_encoding, s.schemas[c.schema_id].name, dict(c.metadata))
                           for c in s.channels.values()),
    }
    return msgs, meta, summary


def test_the_recorder_s_log_reads_back_as_the_library_writer_s(log, tmp_path):
    items = [(t, d) for t, d, _, _ in _payloads(log)]
    junk = [(topics.CLOCK, b'{"seq":0,"garbage"'), ("epg/not/a/topic", b"{}")]
    items = items[:100] + junk + items[100:]   # two rejected messages: their channel too
    files = {}
    for name in ("ours", "library"):
        path = str(tmp_path / f"{name}.mcap")
        writer = None if name == "ours" else LibraryLogWriter(path, {"scenario_name": "test"}, CHUNK_CAP_BYTES)
        rec = Recorder(path, {"scenario_name": "test"}, threaded=False, validate=True, writer=writer)
        for topic, payload in items:
            rec.on_payload(topic, payload)
        check = rec.close()
        assert check["ok"] and sum(check["rejected"].values()) == 2
        files[name] = path
    ours, theirs = _read_all(files["ours"]), _read_all(files["library"])
    assert len(ours[0]) == len(items)
    assert ours[0] == theirs[0]          # every message, in file order
    assert ours[1] == theirs[1]          # metadata (manifest, count check)
    assert ours[2] == theirs[2]          # summary: counts, start/end, chunks, channels
    starts = [c[0] for c in ours[2]["chunks"]]   # a chunk ends at the first grant CHUNK_SPAN_NS after it began
    assert len(starts) >= 86400e9 / (2 * CHUNK_SPAN_NS)  # a day of grants at most 1 h apart
    assert all(b - a >= CHUNK_SPAN_NS for a, b in zip(starts, starts[1:]))
    with open(files["ours"], "rb") as fh:  # the streaming reader (recovery path) agrees
        assert [(c.topic, m.log_time, m.publish_time, m.sequence, m.data)
                for _, c, m in NonSeekingReader(fh, validate_crcs=True).iter_messages()] == theirs[0]
    assert list(iter_raw(files["ours"])) == list(iter_raw(files["library"]))
    wanted = sorted({t for t, _ in items if t.startswith("epg/")})[:6]
    assert read_log(files["ours"], wanted) == read_log(files["library"], wanted)
