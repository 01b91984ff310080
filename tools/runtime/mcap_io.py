"""MCAP recording and reading: the only module that imports mcap.

Recording: one channel per topic (``json`` message encoding, ``jsonschema`` schema from
the registry), log_time = the message's simulated time ``t_ns``, publish_time = the
simulated time it was sent (``pub_ns``), zstd-compressed chunks. The run manifest is an
MCAP metadata record. The writer also checks, per topic, that sequence numbers arrive
complete and in order, so a lost message is known the moment it is lost.
"""
from __future__ import annotations

import json
import re
from typing import Iterator

from mcap.reader import NonSeekingReader, make_reader
from mcap.writer import CompressionType, Writer

from interfaces import codec, registry

_HEAD = re.compile(rb'^\{"seq":(\d+),"pub_ns":(-?\d+),"t_ns":(-?\d+)')


def envelope(payload: bytes) -> tuple[int, int, int]:
    """(seq, pub_ns, t_ns) of an encoded message, without decoding all of it."""
    m = _HEAD.match(payload)
    if not m:
        raise ValueError(f"not an epg message payload: {payload[:60]!r}")
    return int(m.group(1)), int(m.group(2)), int(m.group(3))


class McapLogWriter:
    """Writes encoded messages to an MCAP file and counts them per topic."""

    def __init__(self, path: str, manifest: dict[str, str] | None = None, chunk_size: int = 1 << 20) -> None:
        self.path = str(path)
        self._fh = open(self.path, "wb")
        self._w = Writer(self._fh, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._w.start(profile="", library="epgemini")
        self._channels: dict[str, int] = {}
        self._schemas: dict[type, int] = {}
        self.counts: dict[str, int] = {}
        self.gaps: list[str] = []
        self.first_log_ns: int | None = None
        self.last_log_ns: int | None = None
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

    def write(self, topic: str, payload: bytes) -> None:
        seq, pub_ns, t_ns = envelope(payload)
        cid = self._channels.get(topic)
        if cid is None:
            cid = self._channel(topic)
        n = self.counts.get(topic, 0)
        if seq != n and len(self.gaps) < 20:
            self.gaps.append(f"{topic}: expected seq {n}, got {seq}")
        self.counts[topic] = n + 1
        self._w.add_message(cid, log_time=t_ns, data=payload, publish_time=pub_ns, sequence=seq)
        if self.first_log_ns is None or t_ns < self.first_log_ns:
            self.first_log_ns = t_ns
        if self.last_log_ns is None or t_ns > self.last_log_ns:
            self.last_log_ns = t_ns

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
        self._w.add_message(channel_id, log_time=log_ns, data=payload, publish_time=log_ns, sequence=seq)

    def add_metadata(self, name: str, data: dict) -> None:
        self._w.add_metadata(name, {k: v if isinstance(v, str) else json.dumps(v) for k, v in data.items()})

    def close(self) -> None:
        if self._fh is not None:
            self._w.finish()
            self._fh.close()
            self._fh = None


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
    """(topic, decoded message, log_time_ns) in log-time order."""
    for topic, data, log_ns, _ in iter_raw(path, topics):
        msg, _, _ = codec.decode(topic, data)
        yield topic, msg, log_ns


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
    import struct

    from mcap.data_stream import ReadDataStream
    from mcap.records import Chunk, MessageIndex

    out: dict[str, list[bytes]] = {t: [] for t in topics}
    with open(path, "rb") as fh:
        try:
            s = make_reader(fh).get_summary()
        except Exception:  # noqa: BLE001 - no footer: fall back to the streaming reader
            s = None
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
