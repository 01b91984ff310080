"""MCAP recording and reading: the only module that imports mcap.

Recording: one channel per topic (``json`` message encoding, ``jsonschema`` schema from
the registry), zstd-compressed chunks, the run manifest as an MCAP metadata record. Times
follow the MCAP specification, in simulated UTC ns: ``publish_time`` = when the message was
sent (the envelope's ``pub_ns``), ``log_time`` = when the recorder received it, which the
recorder defines as the simulated time of the grant that delivers it (so
``publish_time <= log_time`` always); the data time stays in the payload's ``t_ns``. The
writer checks, per topic, that sequence numbers arrive complete and in order, so a lost
message is known the moment it is lost.

Crash safety: the file is written unbuffered, so every finished chunk is in the operating
system the moment it is finished (a SIGKILL of the recorder loses only the open chunk);
chunks end when the recorder ends a batch (the messages one grant delivers) at least
:data:`CHUNK_SPAN_NS` of simulated time after the chunk's first message: with the span 0, at
every grant, so a crash loses only the grant in progress (measured on the default scenario:
~70 chunks per simulated day, a file 8 % larger than with 1 MiB chunks). Copies without
batches end a chunk every :data:`CHUNK_BYTES` of uncompressed records (about 4.5 simulated
hours of traffic). Both rules depend
on the messages alone, so two runs with the same messages write the same chunks. :func:`salvage` rebuilds a valid file from the complete records of a damaged one.
"""
from __future__ import annotations

import hashlib
import json
import os
import re
from typing import Iterator

from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from interfaces import codec, registry

#: A chunk ends once it holds this many bytes of uncompressed records ...
CHUNK_BYTES = 256 * 1024
#: ... or at the end of a recorder batch (one grant) when it spans this much simulated time.
CHUNK_SPAN_NS = 0
#: Log-only channel of the messages the recorder refused (unknown topic, undecodable, duplicate).
REJECTED_TOPIC = "epg/_rejected"
REJECTED_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "epg.RejectedMessage.v1",
    "description": "A message the recorder refused: where it came, how big it was, the SHA-256 of its raw "
                   "bytes and why (the bytes themselves are not kept).",
    "type": "object",
    "properties": {
        "t_ns": {"type": "integer", "description": "simulated UTC ns of the last grant the recorder had seen"},
        "topic": {"type": "string"},
        "size_bytes": {"type": "integer", "minimum": 0},
        "sha256": {"type": "string", "pattern": "^[0-9a-f]{64}$"},
        "reason": {"type": "string"},
    },
    "required": ["t_ns", "topic", "size_bytes", "sha256", "reason"],
    "additionalProperties": False,
}

_HEAD = re.compile(rb'^\{"seq":(\d+),"pub_ns":(-?\d+),"t_ns":(-?\d+)')


def envelope(payload: bytes) -> tuple[int, int, int]:
    """(seq, pub_ns, t_ns) of an encoded message, without decoding all of it."""
    m = _HEAD.match(payload)
    if not m:
        raise ValueError(f"not an epg message payload: {payload[:60]!r}")
    return int(m.group(1)), int(m.group(2)), int(m.group(3))


def rejected_record(t_ns: int, topic: str, payload: bytes, reason: str) -> bytes:
    """The JSON payload of an :data:`REJECTED_TOPIC` message (:data:`REJECTED_SCHEMA`)."""
    return json.dumps({"t_ns": int(t_ns), "topic": str(topic), "size_bytes": len(payload),
                       "sha256": hashlib.sha256(payload).hexdigest(), "reason": str(reason)[:300]},
                      separators=(",", ":"), ensure_ascii=True).encode()


class _UnbufferedFile:
    """Each write goes to the operating system at once (what a SIGKILL cannot take back).

    The mcap Writer wraps raw files in a BufferedWriter, hence this small non-RawIOBase
    wrapper; the Writer writes whole records (a chunk, its message indexes) per call.
    """

    def __init__(self, path: str) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._pos = 0

    def write(self, data) -> int:
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
        self._pos += len(data)
        return len(data)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        pass

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


class McapLogWriter:
    """Writes encoded messages to an MCAP file and counts them per topic."""

    def __init__(self, path: str, manifest: dict[str, str] | None = None, chunk_size: int = CHUNK_BYTES,
                 chunk_span_ns: int = CHUNK_SPAN_NS) -> None:
        self.path = str(path)
        self._fh = _UnbufferedFile(self.path)
        # No summary offsets: mcap 1.6 writes one to an absent index group (an error in MCAP doctor);
        # readers find the summary records without them.
        self._w = Writer(self._fh, chunk_size=chunk_size, compression=CompressionType.ZSTD,
                         use_summary_offsets=False)
        self._w.start(profile="", library="epgemini")
        self._channels: dict[str, int] = {}
        self._schemas: dict[type, int] = {}
        self.counts: dict[str, int] = {}
        self.rejected = 0
        self._rejected_cid: int | None = None
        self.gaps: list[str] = []
        self.first_log_ns: int | None = None
        self.last_log_ns: int | None = None
        self.chunk_span_ns = chunk_span_ns
        self._chunk_first_ns: int | None = None
        if manifest:
            self._w.add_metadata("manifest", {k: str(v) for k, v in manifest.items()})

    def _channel(self, topic: str) -> int:
        cls = registry.type_for_topic(topic)
        sid = self._schemas.get(cls)
        if sid is None:
            sid = self._w.register_schema(registry.schema_name(cls), "jsonschema", registry.schema_json(cls).encode())
            self._schemas[cls] = sid
        cid = self._w.register_channel(topic, "json", sid, {"schema_version": str(cls.SCHEMA_VERSION)})
        self._channels[topic] = cid
        return cid

    def write(self, topic: str, payload: bytes, log_ns: int | None = None,
              seq_pub: tuple[int, int] | None = None) -> None:
        """One encoded message; ``log_ns`` = when it was received (simulated UTC ns, default and
        lower bound: its ``pub_ns``, as the MCAP specification has ``publish_time <= log_time``).
        ``seq_pub``: the payload's (seq, pub_ns) when the caller has already read its :func:`envelope`.

        A copy of a recorded :data:`REJECTED_TOPIC` message keeps its channel and is not counted.
        """
        if topic == REJECTED_TOPIC:
            self.write_rejected(json.loads(payload)["t_ns"] if log_ns is None else log_ns, payload)
            return
        seq, pub_ns = envelope(payload)[:2] if seq_pub is None else seq_pub
        log_ns = pub_ns if log_ns is None or log_ns < pub_ns else log_ns
        cid = self._channels.get(topic)
        if cid is None:
            cid = self._channel(topic)
        n = self.counts.get(topic, 0)
        if seq != n and len(self.gaps) < 20:
            self.gaps.append(f"{topic}: expected seq {n}, got {seq}")
        self.counts[topic] = n + 1
        self._add(cid, log_ns, payload, pub_ns, seq)

    def _add(self, cid: int, log_ns: int, payload: bytes, pub_ns: int, seq: int) -> None:
        before = self._fh.tell()
        self._w.add_message(cid, log_time=log_ns, data=payload, publish_time=pub_ns, sequence=seq)
        if self._fh.tell() != before:  # the Writer ended a chunk (size rule) with this message
            self._chunk_first_ns = None
        elif self._chunk_first_ns is None:
            self._chunk_first_ns = log_ns
        if self.first_log_ns is None or log_ns < self.first_log_ns:
            self.first_log_ns = log_ns
        if self.last_log_ns is None or log_ns > self.last_log_ns:
            self.last_log_ns = log_ns

    def end_batch(self, now_ns: int) -> None:
        """The recorder finished the messages of one grant (simulated time ``now_ns``): end the
        open chunk if it is :attr:`chunk_span_ns` old, so a crash loses little."""
        if self._chunk_first_ns is not None and now_ns - self._chunk_first_ns >= self.chunk_span_ns:
            self._w.flush()
            self._chunk_first_ns = None

    def write_rejected(self, log_ns: int, record: bytes) -> None:
        """A :func:`rejected_record` on the log-only :data:`REJECTED_TOPIC` channel (not counted)."""
        if self._rejected_cid is None:
            self._rejected_cid = self.add_json_channel(REJECTED_TOPIC, REJECTED_SCHEMA["title"],
                                                       json.dumps(REJECTED_SCHEMA))
        self._add(self._rejected_cid, log_ns, record, log_ns, self.rejected)
        self.rejected += 1

    def add_json_channel(self, topic: str, schema_name: str, schema_text: str) -> int:
        """A channel outside the registry (e.g. Foxglove's own schemas); returns its id."""
        return self.add_channel(topic, schema_name, "jsonschema", schema_text.encode(), "json")

    def add_channel(self, topic: str, schema_name: str, schema_encoding: str, schema_data: bytes,
                    message_encoding: str) -> int:
        """A channel outside the registry in any MCAP encoding (e.g. ``protobuf`` with a
        FileDescriptorSet, as the Foxglove SDK gives its schemas); returns its id."""
        sid = self._w.register_schema(schema_name, schema_encoding, schema_data)
        return self._w.register_channel(topic, message_encoding, sid)

    def write_json(self, channel_id: int, log_ns: int, payload: bytes, seq: int = 0) -> None:
        """A message on a channel from :meth:`add_json_channel` or :meth:`add_channel`
        (log and publish time = ``log_ns``; the payload in that channel's encoding)."""
        self._add(channel_id, log_ns, payload, log_ns, seq)

    def add_metadata(self, name: str, data: dict) -> None:
        self._w.add_metadata(name, {k: v if isinstance(v, str) else json.dumps(v) for k, v in data.items()})

    def close(self) -> None:
        if self._fh is not None:
            self._w.finish()
            self._fh.close()
            self._fh = None



class MemoryLogWriter(McapLogWriter):
    """The recorder's writer when no log file is wanted (a campaign run whose log is deleted).

    The same per-topic counts and sequence checks as :class:`McapLogWriter` (so the count check
    is unchanged), but no file: only the payloads of ``keep_topics`` are kept, per topic in
    recorded order, with the metadata records. :meth:`log_parts` returns them in the form of
    :func:`read_log`, i.e. what reading the MCAP file back would give, without writing,
    compressing and decoding a file that is deleted right after.
    """

    def __init__(self, manifest: dict[str, str] | None = None, keep_topics=()) -> None:
        self.path = None
        self._fh = None
        self._channels = {}
        self._topic_of: dict[int, str] = {}
        self._kept: dict[str, list[bytes]] = {t: [] for t in keep_topics}
        self._metadata: dict[str, dict[str, str]] = {}
        self.counts = {}
        self.rejected = 0
        self._rejected_cid = None
        self.gaps = []
        self.first_log_ns = self.last_log_ns = None
        self.chunk_span_ns = CHUNK_SPAN_NS
        self._chunk_first_ns = None
        if manifest:
            self._metadata["manifest"] = {k: str(v) for k, v in manifest.items()}

    def _channel(self, topic: str) -> int:
        registry.type_for_topic(topic)   # an unknown topic fails as in the file writer
        cid = self._channels[topic] = self.add_channel(topic, "", "", b"", "json")
        return cid

    def add_channel(self, topic: str, schema_name: str, schema_encoding: str, schema_data: bytes,
                    message_encoding: str) -> int:
        cid = len(self._topic_of) + 1
        self._topic_of[cid] = topic
        return cid

    def _add(self, cid: int, log_ns: int, payload: bytes, pub_ns: int, seq: int) -> None:
        kept = self._kept.get(self._topic_of[cid])
        if kept is not None:
            kept.append(payload)
        if self.first_log_ns is None or log_ns < self.first_log_ns:
            self.first_log_ns = log_ns
        if self.last_log_ns is None or log_ns > self.last_log_ns:
            self.last_log_ns = log_ns

    def end_batch(self, now_ns: int) -> None:
        pass

    def add_metadata(self, name: str, data: dict) -> None:
        self._metadata[name] = {k: v if isinstance(v, str) else json.dumps(v) for k, v in data.items()}

    def close(self) -> None:
        pass

    def log_parts(self) -> tuple[dict, dict[str, list[bytes]], dict[str, int]]:
        """(metadata, kept payloads per topic, message count per topic): :func:`read_log` of the
        file :class:`McapLogWriter` would have written (rejected messages counted on their channel)."""
        counts = dict(self.counts)
        if self.rejected:
            counts[REJECTED_TOPIC] = self.rejected
        return dict(self._metadata), {t: list(p) for t, p in self._kept.items()}, counts


def salvage(src: str, dst: str) -> dict:
    """Copy every complete message of a damaged MCAP file into a new, valid one.

    For a log whose writer was killed (no summary, no footer) or a file cut anywhere: mcap's
    sequential :class:`mcap.stream_reader.StreamReader` reads records from the start, with
    chunk CRCs checked, until the first record that is cut or corrupt; every schema, channel,
    message (with its log and publish time and sequence) and metadata record before that point
    is written to ``dst``, with a ``salvage`` metadata record saying what was read. A chunk
    the cut went through is lost whole (its compressed data cannot be checked), which the
    chunk rules of :class:`McapLogWriter` keep small.

    Returns ``{"messages", "per_topic", "complete", "stopped", "bytes_read", "bytes"}``;
    ``complete`` is True when the data section was read to its end.
    """
    from mcap.records import DataEnd

    size = os.path.getsize(src)
    out_schema: dict[int, int] = {}
    out_channel: dict[int, tuple[int, str]] = {}
    per_topic: dict[str, int] = {}
    complete, stopped, n, orphans = False, None, 0, 0
    with open(src, "rb") as fh, open(dst, "wb") as out:
        w = Writer(out, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD, use_summary_offsets=False)
        w.start(profile="", library="epgemini salvage")
        reader = StreamReader(fh, validate_crcs=True, record_size_limit=max(size, 1))
        try:
            for rec in reader.records:
                if isinstance(rec, Schema):
                    if rec.id not in out_schema:
                        out_schema[rec.id] = w.register_schema(rec.name, rec.encoding, rec.data)
                elif isinstance(rec, Channel):
                    if rec.id not in out_channel:
                        cid = w.register_channel(rec.topic, rec.message_encoding, out_schema.get(rec.schema_id, 0),
                                                 dict(rec.metadata))
                        out_channel[rec.id] = (cid, rec.topic)
                elif isinstance(rec, Message):
                    ch = out_channel.get(rec.channel_id)
                    if ch is None:
                        orphans += 1
                        continue
                    w.add_message(ch[0], log_time=rec.log_time, data=rec.data, publish_time=rec.publish_time,
                                  sequence=rec.sequence)
                    per_topic[ch[1]] = per_topic.get(ch[1], 0) + 1
                    n += 1
                elif isinstance(rec, Metadata):
                    w.add_metadata(rec.name, dict(rec.metadata))
                elif isinstance(rec, DataEnd):
                    complete = True
                    break
        except Exception as exc:  # noqa: BLE001 - the first damaged record ends the salvage
            stopped = f"{type(exc).__name__}: {exc}"[:200] or type(exc).__name__
        read = fh.tell()
        w.add_metadata("salvage", {"source": os.path.basename(src), "messages": str(n), "complete": str(complete),
                                   "stopped": stopped or "", "orphan_messages": str(orphans)})
        w.finish()
    return {"messages": n, "per_topic": dict(sorted(per_topic.items())), "complete": complete, "stopped": stopped,
            "bytes_read": read, "bytes": size, "orphan_messages": orphans}


def _reader(fh):
    try:
        r = make_reader(fh)
        r.get_summary()
        return r
    except Exception:  # a file without footer (writer killed): read every complete chunk
        fh.seek(0)
        return NonSeekingReader(fh)


def iter_raw(path: str, topics: list[str] | None = None, start_ns: int | None = None,
             end_ns: int | None = None) -> Iterator[tuple[str, bytes, int, int]]:
    """(topic, payload, log_time_ns, publish_time_ns) in log-time order (recorded order for ties).

    ``start_ns`` inclusive, ``end_ns`` exclusive (simulated UTC ns).
    """
    with open(path, "rb") as fh:
        r = _reader(fh)
        for _, channel, message in r.iter_messages(topics=topics, starting_at=start_ns, ending_before=end_ns,
                                                   log_time_order=True):
            yield channel.topic, message.data, message.log_time, message.publish_time


def read_messages(path: str, topics: list[str] | None = None) -> Iterator[tuple[str, object, int]]:
    """(topic, decoded message, log_time_ns) in log-time order; log-only channels (rejected
    messages, Foxglove copies), which have no message type, are skipped."""
    known: dict[str, bool] = {}
    for topic, data, log_ns, _ in iter_raw(path, topics):
        ok = known.get(topic)
        if ok is None:
            ok = known[topic] = is_message_topic(topic)
        if ok:
            msg, _, _ = codec.decode(topic, data)
            yield topic, msg, log_ns


def is_message_topic(topic: str) -> bool:
    """True for a topic of the message registry (False for log-only channels)."""
    try:
        registry.type_for_topic(topic)
        return True
    except KeyError:
        return False


def read_metadata(path: str) -> dict[str, dict[str, str]]:
    out = {}
    with open(path, "rb") as fh:
        r = _reader(fh)
        for rec in r.iter_metadata():
            out[rec.name] = dict(rec.metadata)
    return out


def summary_counts(path: str) -> dict[str, int]:
    """Message count per topic from the MCAP summary (fast), or by reading everything."""
    with open(path, "rb") as fh:
        r = make_reader(fh)
        s = r.get_summary()
        if s is not None and s.statistics is not None:
            return {s.channels[cid].topic: n for cid, n in s.statistics.channel_message_counts.items()}
    counts: dict[str, int] = {}
    for topic, _, _, _ in iter_raw(path):
        counts[topic] = counts.get(topic, 0) + 1
    return counts


def log_summary(path: str):
    """The MCAP summary section (statistics, channels, schemas), or None for a file without footer."""
    with open(path, "rb") as fh:
        try:
            return make_reader(fh).get_summary()
        except Exception:  # noqa: BLE001 - a truncated file has no summary
            return None


def read_topic_payloads(path: str, topics: list[str]) -> dict[str, list[bytes]]:
    """Payloads of the given topics only, per topic in recorded order, via the chunk and message
    indexes: only the chunks holding a wanted channel are decompressed and only the wanted
    messages are sliced out (the reader's own ``iter_messages`` parses every record of every
    chunk: ~7x slower for the few topics the analysis needs). A file without a summary or
    message indexes (writer killed) is read record by record instead.
    """
    with open(path, "rb") as fh:
        try:
            s = make_reader(fh).get_summary()
        except Exception:  # noqa: BLE001 - no footer: fall back to the streaming reader
            s = None
        return _topic_payloads(fh, s, path, topics)


def read_log(path: str, topics: list[str]) -> tuple[dict, dict[str, list[bytes]], dict[str, int] | None]:
    """(:func:`read_metadata`, :func:`read_topic_payloads`, :func:`summary_counts`) of a log with
    one reader, so the summary section (some 20,000 records for the default run) is parsed once;
    the counts are None when the file cannot be counted (no footer and a damaged record)."""
    with open(path, "rb") as fh:
        try:
            r = make_reader(fh)
            s = r.get_summary()
        except Exception:  # noqa: BLE001 - no footer: the functions' own fallbacks
            s = None
        if s is None or s.statistics is None:
            meta, raw = read_metadata(path), read_topic_payloads(path, topics)
            try:
                counts = summary_counts(path)
            except Exception:  # noqa: BLE001 - a log without footer: the caller counts what was read
                counts = None
            return meta, raw, counts
        meta = {rec.name: dict(rec.metadata) for rec in r.iter_metadata()}
        counts = {s.channels[cid].topic: n for cid, n in s.statistics.channel_message_counts.items()}
        return meta, _topic_payloads(fh, s, path, topics), counts


def _topic_payloads(fh, s, path: str, topics: list[str]) -> dict[str, list[bytes]]:
    """:func:`read_topic_payloads` on an open file with its summary ``s`` (None: no footer)."""
    import struct

    from mcap.data_stream import ReadDataStream
    from mcap.records import Chunk, MessageIndex

    out: dict[str, list[bytes]] = {t: [] for t in topics}
    if s is None or not s.chunk_indexes or any(not ci.message_index_offsets for ci in s.chunk_indexes):
        for topic, data, _, _ in iter_raw(path, topics):
            out[topic].append(data)
        return out
    want = {cid: ch.topic for cid, ch in s.channels.items() if ch.topic in out}
    dz = None
    for ci in sorted(s.chunk_indexes, key=lambda c: c.chunk_start_offset):
        cids = [c for c in ci.message_index_offsets if c in want]
        if not cids:
            continue
        fh.seek(ci.chunk_start_offset + 9)  # opcode (1) + record length (8)
        chunk = Chunk.read(ReadDataStream(fh))
        if chunk.compression == "zstd":
            import zstandard

            dz = dz or zstandard.ZstdDecompressor()
            data = dz.decompress(chunk.data, max_output_size=chunk.uncompressed_size)
        elif chunk.compression == "":
            data = chunk.data
        else:  # lz4 & co.: let the reader handle it
            out = {t: [] for t in topics}
            for topic, payload, _, _ in iter_raw(path, topics):
                out[topic].append(payload)
            return out
        entries = []
        for c in cids:
            fh.seek(ci.message_index_offsets[c] + 9)
            entries += [(off, want[c]) for _, off in MessageIndex.read(ReadDataStream(fh)).records]
        entries.sort()  # recorded order within the chunk
        for off, topic in entries:
            (length,) = struct.unpack_from("<Q", data, off + 1)
            # message record: opcode, length, channel u16, sequence u32, log_time u64, publish_time u64, data
            out[topic].append(data[off + 31:off + 9 + length])
    return out
