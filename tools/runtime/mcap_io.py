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
:data:`CHUNK_SPAN_NS` (1 h) of simulated time after the chunk's first message, so a crash
loses at most the last simulated hour and the grant in progress (the default run: ~16 chunks
per simulated day, 1,622 in all, ~22 kB of zstd each; a few hundredths of a second of the
run's wall). Copies without batches end a chunk every :data:`CHUNK_BYTES` of uncompressed
records (about 4.5 simulated hours of traffic). Both rules depend on the messages alone, so
two runs with the same messages write the same chunks.

Why not a chunk per grant (the span 0, 7,817 chunks): ``zstd`` compression and the file
write release the GIL, and while the truth's work-ahead thread holds it for its Python parts
the main thread waits for it back (the switch interval, longer on a loaded machine): per 20
simulated days ``_end_chunk`` took 0.6 s of wall on an idle machine and 1.9-3.4 s on a loaded
one, for 0.3 s of CPU; with 1-h chunks 0.13-0.5 s, and the file is 13 % smaller (the default
run: 45.3 against 51.8 MB).

:func:`salvage` rebuilds a valid file from the complete records of a damaged one.

Speed: :class:`ChunkedWriter` writes what ``mcap.writer.Writer`` writes (byte for byte at the
same zstd level) with a message's work cut to one struct pack into the open chunk, and the
recorder hands each grant's messages to :meth:`McapLogWriter.write_batch` in one loop: ~1.7 µs
per message including zstd, against ~6 µs through ``Writer.add_message``.
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import struct
import zlib
from typing import Iterator

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Message, Metadata, MetadataIndex,
                          Schema, Statistics)
from mcap.stream_reader import StreamReader
from mcap.writer import MCAP0_MAGIC, CompressionType, Writer

from interfaces import codec, registry

#: A chunk ends once it holds this many bytes of uncompressed records ...
CHUNK_BYTES = 256 * 1024
#: ... or at the end of a recorder batch (one grant) when it spans this much simulated time
#: (what a crash of the recorder loses at most, besides the grant in progress).
CHUNK_SPAN_NS = 3600 * 10**9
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

#: The envelope at the start of an encoded message: seq, pub_ns, t_ns (:mod:`interfaces.codec`).
ENVELOPE = re.compile(rb'^\{"seq":(\d+),"pub_ns":(-?\d+),"t_ns":(-?\d+)')


def envelope(payload: bytes) -> tuple[int, int, int]:
    """(seq, pub_ns, t_ns) of an encoded message, without decoding all of it."""
    m = ENVELOPE.match(payload)
    if not m:
        raise ValueError(f"not an epg message payload: {payload[:60]!r}")
    seq, pub_ns, t_ns = m.groups()
    return int(seq), int(pub_ns), int(t_ns)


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


#: zstd level of the chunks: level 1 compresses the recorder's JSON chunks both faster (0.6 against
#: 0.9 µs per message) and smaller (-0.7 %) than level 3, the mcap library's default.
ZSTD_LEVEL = 1
_MSG_HEAD = struct.Struct("<BQHIQQ")   # Message record: opcode, record length, channel id, sequence, log time, publish time
_INDEX_HEAD = struct.Struct("<BQHI")   # MessageIndex record: opcode, record length, channel id, entries length
_OP_MESSAGE, _OP_MESSAGE_INDEX = int(Opcode.MESSAGE), int(Opcode.MESSAGE_INDEX)
_MSG_FIELDS = _MSG_HEAD.size - 9       # channel id, sequence, log time, publish time: 22 bytes


class ChunkedWriter:
    """The file :class:`mcap.writer.Writer` writes (chunked, zstd, every index, statistics, no summary
    offsets), at a fraction of its CPU per message.

    The library builds each Message record with ~8 ``struct.pack`` calls and ~10 ``BytesIO``
    writes (~4 µs); here a message is one precompiled pack of its 31-byte head and the data
    appended to the open chunk's ``bytearray``, and two integers on its channel's message index
    (a flat ``[log_time, offset, ...]`` list per channel, packed in one call when the chunk ends).
    Every other record (header, schema, channel, chunk, chunk index, metadata and its index,
    statistics, data end, footer) is written with the library's own record classes, in the
    library's order and with its rules (schemas and channels inside the open chunk, a chunk ends
    once its uncompressed records exceed ``chunk_size`` or at :meth:`flush`, a chunk without
    messages is never written, metadata between chunks), so with ``zstd_level=3`` (the level of
    the library's ``zstandard.compress``) the file is byte for byte the library's
    (tests/tools/test_mcap_io.py).

    Hot-path callers may append a message themselves exactly as :meth:`add_message` does:
    ``chunk`` and ``index`` are only ever cleared in place, never replaced.
    """

    def __init__(self, stream, chunk_size: int = 1024 * 1024, zstd_level: int = ZSTD_LEVEL) -> None:
        import zstandard

        self.stream = stream
        self.chunk_size = chunk_size
        self.chunk = bytearray()                 # the open chunk's records, uncompressed
        self.index: dict[int, list[int]] = {}    # channel id -> [log_time, offset, ...] of the open chunk
        self.chunk_first_ns: int | None = None   # log time of the open chunk's first message
        self._zstd = zstandard.ZstdCompressor(level=zstd_level)
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = {}        # channel id -> messages, in order of first message
        self._n_chunks = self._n_metadata = self._n_messages = 0
        self._start_ns = self._end_ns = 0

    # ------------------------------------------------------------------ records
    def start(self, profile: str = "", library: str = "") -> None:
        rb = RecordBuilder()
        Header(profile, library).write(rb)
        self.stream.write(MCAP0_MAGIC + rb.end())

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        self._in_chunk(schema)
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str] | None = None) -> int:
        channel = Channel(id=len(self._channels) + 1, topic=topic, message_encoding=message_encoding,
                          schema_id=schema_id, metadata=dict(metadata or {}))
        self._channels.append(channel)
        self._in_chunk(channel)
        return channel.id

    def _in_chunk(self, record) -> None:
        rb = RecordBuilder()
        record.write(rb)
        self.chunk += rb.end()
        if len(self.chunk) > self.chunk_size:
            self._end_chunk()

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0) -> None:
        chunk, index = self.chunk, self.index
        # the head first: a field out of range (struct.error) changes nothing
        head = _MSG_HEAD.pack(_OP_MESSAGE, _MSG_FIELDS + len(data), channel_id, sequence, log_time, publish_time)
        entries = index.get(channel_id)
        if entries is None:
            if not index:
                self.chunk_first_ns = log_time
            entries = index[channel_id] = []
        entries += (log_time, len(chunk))
        chunk += head
        chunk += data
        if len(chunk) > self.chunk_size:
            self._end_chunk()

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        rb = RecordBuilder()
        Metadata(name=name, metadata=data).write(rb)
        rec = rb.end()
        self._metadata_indexes.append(MetadataIndex(offset=self.stream.tell(), length=len(rec), name=name))
        self._n_metadata += 1
        self.stream.write(rec)

    def flush(self) -> None:
        """End the open chunk (if it holds a message): the chunk and its message indexes in one write."""
        self._end_chunk()

    def _end_chunk(self) -> None:
        index = self.index
        if not index:
            return
        chunk = self.chunk
        start_ns = min(min(e[0::2]) for e in index.values())
        end_ns = max(0, max(max(e[0::2]) for e in index.values()))
        compressed = self._zstd.compress(chunk)
        rb = RecordBuilder()
        Chunk(compression="zstd", data=compressed, message_start_time=start_ns, message_end_time=end_ns,
              uncompressed_crc=zlib.crc32(chunk), uncompressed_size=len(chunk)).write(rb)
        parts = [rb.end()]
        offset = self.stream.tell()
        pos = index_start = offset + len(parts[0])
        offsets, counts = {}, self._counts
        for cid, e in index.items():
            n = len(e)
            rec = _INDEX_HEAD.pack(_OP_MESSAGE_INDEX, 6 + 8 * n, cid, 8 * n) + struct.pack(f"<{n}Q", *e)
            parts.append(rec)
            offsets[cid] = pos
            pos += len(rec)
            counts[cid] = counts.get(cid, 0) + n // 2
            self._n_messages += n // 2
        self._start_ns = start_ns if self._n_chunks == 0 else min(self._start_ns, start_ns)
        self._end_ns = max(self._end_ns, end_ns)
        self._n_chunks += 1
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=start_ns, message_end_time=end_ns, chunk_start_offset=offset,
            chunk_length=len(parts[0]), message_index_offsets=offsets, message_index_length=pos - index_start,
            compression="zstd", compressed_size=len(compressed), uncompressed_size=len(chunk)))
        self.stream.write(b"".join(parts))
        chunk.clear()
        index.clear()
        self.chunk_first_ns = None

    def finish(self) -> None:
        """The data end, the summary (schemas, channels, statistics, chunk and metadata indexes), the footer."""
        self._end_chunk()
        rb = RecordBuilder()
        DataEnd(0).write(rb)
        self.stream.write(rb.end())
        summary_start = self.stream.tell()
        rb = RecordBuilder()
        for rec in (*self._schemas, *self._channels):
            rec.write(rb)
        Statistics(message_count=self._n_messages, schema_count=len(self._schemas),
                   channel_count=len(self._channels), attachment_count=0, metadata_count=self._n_metadata,
                   chunk_count=self._n_chunks, message_start_time=self._start_ns, message_end_time=self._end_ns,
                   channel_message_counts=self._counts).write(rb)
        for rec in (*self._chunk_indexes, *self._metadata_indexes):
            rec.write(rb)
        summary = rb.end()
        summary_start = summary_start if summary else 0
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, 0), zlib.crc32(summary))
        rb = RecordBuilder()
        Footer(summary_start=summary_start, summary_offset_start=0, summary_crc=crc).write(rb)
        self.stream.write(summary + rb.end() + MCAP0_MAGIC)


class McapLogWriter:
    """Writes encoded messages to an MCAP file and counts them per topic."""

    def __init__(self, path: str, manifest: dict[str, str] | None = None, chunk_size: int = CHUNK_BYTES,
                 chunk_span_ns: int = CHUNK_SPAN_NS, zstd_level: int = ZSTD_LEVEL) -> None:
        self.path = str(path)
        self._fh = _UnbufferedFile(self.path)
        # No summary offsets: mcap 1.6 writes one to an absent index group (an error in MCAP doctor);
        # readers find the summary records without them.
        self._w = ChunkedWriter(self._fh, chunk_size, zstd_level)
        self._w.start(profile="", library="epgemini")
        self._channels: dict[str, int] = {}
        self._schemas: dict[type, int] = {}
        self.counts: dict[str, int] = {}
        self.rejected = 0
        self._rejected_cid: int | None = None
        self.gaps: list[str] = []
        self.chunk_span_ns = chunk_span_ns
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

    def _gap(self, topic: str, expected: int, seq: int) -> None:
        if len(self.gaps) < 20:
            self.gaps.append(f"{topic}: expected seq {expected}, got {seq}")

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
        if seq != n:
            self._gap(topic, n, seq)
        self.counts[topic] = n + 1
        self._add(cid, log_ns, payload, pub_ns, seq)

    def write_batch(self, log_ns: int, entries) -> None:
        """The messages one grant delivers (simulated UTC ns ``log_ns``), in the order given, then
        :meth:`end_batch`: what :meth:`write` of each and ``end_batch(log_ns)`` would do, in one loop.

        ``entries``: tuples ``(pub_ns, _, _, topic, seq, payload)`` (the recorder's batch
        entries), ``seq`` and ``pub_ns`` read from the payload's envelope, topics of the message
        registry only; each message's log time is ``max(log_ns, pub_ns)``.
        """
        add = self._w.add_message
        channels, counts = self._channels, self.counts
        for pub_ns, _, _, topic, seq, payload in entries:
            cid = channels.get(topic)
            if cid is None:
                cid = self._channel(topic)
            # first: a field out of range (struct.error) leaves the chunk and the counts as they were
            add(cid, log_ns if log_ns > pub_ns else pub_ns, payload, pub_ns, seq)
            n = counts.get(topic, 0)
            if seq != n:
                self._gap(topic, n, seq)
            counts[topic] = n + 1
        self.end_batch(log_ns)

    def _add(self, cid: int, log_ns: int, payload: bytes, pub_ns: int, seq: int) -> None:
        self._w.add_message(cid, log_ns, payload, pub_ns, seq)

    def end_batch(self, now_ns: int) -> None:
        """The recorder finished the messages of one grant (simulated time ``now_ns``): end the
        open chunk if it is :attr:`chunk_span_ns` old, so a crash loses little."""
        first = self._w.chunk_first_ns
        if first is not None and now_ns - first >= self.chunk_span_ns:
            self._w.flush()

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
        self.chunk_span_ns = CHUNK_SPAN_NS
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

    def write_batch(self, log_ns: int, entries) -> None:
        channels, counts, kept = self._channels, self.counts, self._kept
        for _, _, _, topic, seq, payload in entries:
            if topic not in channels:
                self._channel(topic)
            n = counts.get(topic, 0)
            if seq != n:
                self._gap(topic, n, seq)
            counts[topic] = n + 1
            k = kept.get(topic)
            if k is not None:
                k.append(payload)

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


def schema_mismatches(path: str, key_exprs: list[str] | None = None) -> list[str]:
    """The message channels of a log (those matching ``key_exprs``; None: all) recorded with
    another schema version than this checkout's, as ``"topic: vN in the log, vM here"``; empty
    for a log without summary (its payloads then fail to decode one by one)."""
    from interfaces.bus import key_matches

    s = log_summary(path)
    if s is None:
        return []
    out = []
    for ch in s.channels.values():
        if key_exprs is not None and not any(key_matches(k, ch.topic) for k in key_exprs):
            continue
        try:
            cls = registry.type_for_topic(ch.topic)
        except KeyError:
            continue  # a log-only channel
        logged = ch.metadata.get("schema_version")
        if logged is not None and logged != str(cls.SCHEMA_VERSION):
            out.append(f"{ch.topic}: v{logged} in the log, v{cls.SCHEMA_VERSION} here")
    return sorted(out)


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
