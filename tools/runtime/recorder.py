"""The recorder: every ``epg/**`` message into one MCAP file, and the proof nothing was lost.

Frames: a bus publication may carry several payloads of one topic (one node's step,
:mod:`interfaces.codec`); the recorder splits it and records each payload as its own MCAP
message, so the log is the same whatever the framing.

Transport callbacks only enqueue (a slow disk must never block zenoh, whose blocked puts
eventually close the link and lose messages silently); a writer thread drains the queue
into MCAP. At the run end the per-topic counts written are compared with the totals every
publisher reported (carried by the simulator's RunEnd message): any difference fails the
run loudly.

No message can kill it: a payload on a topic the registry does not know, one that does not
decode, or a second message with a sequence number already recorded goes to the log-only
channel ``epg/_rejected`` (topic, size, SHA-256 of the raw bytes, reason; see
:data:`tools.runtime.mcap_io.REJECTED_SCHEMA`) and is counted; every good message is kept.

Log time (MCAP ``log_time``, when the message was received): the simulated time of the grant
that delivers it, i.e. the first ``epg/sim/clock`` grant (or the RunEnd) whose ``published``
counts include it, which is when every consumer receives it (:mod:`tools.runtime.node`). So
``publish_time`` (the envelope's ``pub_ns``) ``<= log_time`` always, and both are fixed by the
protocol, not by the transport's timing. The recorder holds the messages of a grant until the
grant and everything it counts are in, then writes them as one batch in a fixed order
(publish time, the grant itself last, then data time, topic, sequence): the in-process and
the zenoh run of one scenario write the same messages in the same order, chunk for chunk.
"""
from __future__ import annotations

import json
import queue
import re
import threading
from collections import deque

from interfaces import codec, topics
from tools.runtime.mcap_io import (ENVELOPE, REJECTED_TOPIC, McapLogWriter, envelope, is_message_topic,
                                   rejected_record)

#: Grants that may wait for a message they count before the oldest is written without it
#: (a lost message; the count check then reports it): bounds the memory a loss can hold.
MAX_PENDING_GRANTS = 64
_TRIGGERS = (topics.CLOCK, topics.RUN_END)
CHUNK_CAP_BYTES = 64 << 20  # a chunk ends with a batch (its span); this only caps a pathological one
_head = ENVELOPE.match                       # a payload's envelope: seq, pub_ns, t_ns (mcap_io.envelope)
_seq_head = re.compile(rb'\{"seq":(\d+),').match  # a payload's seq, when the rest of its envelope is bad


class CountMismatch(RuntimeError):
    pass


class Recorder:
    """Records payloads into ``path`` (or into ``writer``); ``validate`` decodes each one first
    (over zenoh anyone may publish; the in-memory bus carries only this process's own encoder output)."""

    def __init__(self, path: str | None, manifest: dict[str, str] | None = None, threaded: bool = True,
                 validate: bool = True, writer=None) -> None:
        # Chunks end with the batches (a grant each), never inside one, once they span an hour of
        # simulated time (mcap_io.CHUNK_SPAN_NS), so a crash loses whole grants, the last hour at most.
        # ``writer`` instead of a file: e.g. a MemoryLogWriter (same counts and checks, no file).
        self.writer = writer if writer is not None else McapLogWriter(path, manifest, chunk_size=CHUNK_CAP_BYTES)
        self.threaded = threaded
        self.validate = validate
        self.run_end = None
        self.error: BaseException | None = None
        self.rejected: dict[str, int] = {}
        self.max_pending = 0   # most grants waiting at once for messages they count
        self.peak_queue = 0    # most payloads seen waiting for the writer thread (sampled by pending())
        self._known: dict[str, dict | bool] = {}                       # topic -> its _held dict, False: unknown
        self._held: dict[str, dict[int, tuple]] = {}                   # topic -> seq -> batch entry (_write_batch)
        self._assigned: dict[str, int] = {}                            # topic -> seqs below are written or lost
        self._ready: dict[str, int] = {}                               # topic -> seqs below are written, lost or held
        self._lost: dict[str, list[tuple[int, int]]] = {}              # seq ranges written past without them
        self._late: dict[str, set[int]] = {}                           # ... and those of them since written
        self._triggers: deque = deque()                                # (t_ns, published) of grants / RunEnd
        self._now_ns = 0                                               # last grant seen (simulated)
        if threaded:
            self._q: queue.SimpleQueue = queue.SimpleQueue()
            self._thread = threading.Thread(target=self._drain, name="mcap-writer", daemon=True)
            self._thread.start()

    # transport callback: enqueue only
    def on_payload(self, topic: str, payload: bytes) -> None:
        """A frame (one payload or several, :mod:`interfaces.codec`): each payload is recorded
        as its own message, exactly as if it had been published alone."""
        if self.threaded:
            self._q.put((topic, payload))
        else:
            self._accept_frame(topic, payload)

    def on_refused(self, topic: str, payload: bytes, reason: str) -> None:
        """What the transport refused below the frames (a forged bundle section): logged as a
        rejected record (``epg/_rejected``), never as a message."""
        if self.threaded:
            self._q.put((topic, payload, reason))
        else:
            self._reject(topic, payload, reason)

    def _accept_frame(self, topic: str, frame) -> None:
        """Split a frame into its payloads; a frame too large, or whose seqs do not increase line
        by line (a forgery: publishers number a topic's messages in framing order), is rejected
        whole, as the nodes refuse it; otherwise each line is accepted or rejected on its own.

        Each line's envelope is read once, here (the seqs of the increase check, and the seq,
        ``pub_ns`` and ``t_ns`` that :meth:`_stage` holds the message by)."""
        try:
            if b"\n" not in frame and len(frame) <= codec.MAX_FRAME_BYTES:
                lines = None
            else:
                data = bytes(frame)
                lines = codec.split_frame(data)
                heads = [_head(line) for line in lines]
                if all(heads):  # (the usual frame: every line has its envelope)
                    seqs = [int(m[1]) for m in heads]
                else:  # the lines that begin with a seq are checked all the same
                    seqs = [int(m[1]) for m in map(_seq_head, lines) if m]
                    heads = None
                if any(a >= b for a, b in zip(seqs, seqs[1:])):
                    raise codec.FrameError(f"{len(lines)} messages whose seqs do not increase")
        except Exception as exc:  # noqa: BLE001 - a frame must never stop the recorder
            self._reject(topic, frame, f"bad frame: {exc}")
            return
        if lines is None:
            self._accept(topic, frame)
        elif heads is None:
            for line in lines:
                self._accept(topic, line)
        elif not self._stage_run(topic, data, lines, heads, seqs):
            for line, m in zip(lines, heads):
                self._accept(topic, line, m)

    def _stage_run(self, topic: str, frame: bytes, lines: list, heads: list, seqs: list) -> bool:
        """The usual frame at once: what :meth:`_stage` of each line does when the lines are the
        next seqs of a known topic that is no trigger (and, with ``validate``, every line decodes
        to its envelope: one decoding of the frame, :func:`interfaces.codec.frame_envelopes`).
        False (and nothing done) for any other frame, which then goes line by line."""
        held = self._known.get(topic)
        if held is None or held is False or topic in _TRIGGERS:
            return False  # (an unknown topic, a topic not seen yet, a trigger)
        ready = self._ready.get(topic, 0)
        stop = ready + len(lines)
        if seqs[0] != ready or seqs[-1] != stop - 1 or not held.keys().isdisjoint(range(ready, stop)):
            return False  # not the next seqs (increasing, so these are consecutive), or some held
        try:
            envs = [(seq, int(m[2]), int(m[3])) for m, seq in zip(heads, seqs)]
            if self.validate and codec.frame_envelopes(topic, frame) != envs:
                return False  # a line that does not decode, or not to its envelope
        except Exception:  # noqa: BLE001 - e.g. a time too long to be an integer: that line is refused on its own
            return False
        for (seq, pub_ns, t_ns), line in zip(envs, lines):
            held[seq] = (pub_ns, False, t_ns, topic, seq, line)
        self._advance(topic, held, stop)
        if self._triggers:
            self._flush_ready()
        return True

    def _drain(self) -> None:
        try:
            while True:
                item = self._q.get()
                if item is None:
                    return
                if len(item) == 2:
                    self._accept_frame(*item)
                else:
                    self._reject(*item)
        except BaseException as exc:  # noqa: BLE001 - only a failing disk gets here; reported by close()
            self.error = exc

    # ------------------------------------------------------------------ intake
    def _accept(self, topic: str, payload, head=None) -> None:
        try:
            reason = self._stage(topic, bytes(payload), head)
        except Exception as exc:  # noqa: BLE001 - a message must never stop the recorder
            reason = f"does not decode: {type(exc).__name__}: {exc}"
        if reason:
            self._reject(topic, payload, reason)

    def _stage(self, topic: str, payload: bytes, head=None) -> str | None:
        """Hold a good message for its batch; return why not, for a bad one. ``head``: the
        payload's envelope match (``_head``), when the caller has it."""
        held = self._known.get(topic)
        if held is None:
            ok = topic != REJECTED_TOPIC and is_message_topic(topic)
            held = self._known[topic] = self._held.setdefault(topic, {}) if ok else False
        if held is False:
            return "unknown topic"
        if head is None:
            seq, pub_ns, t_ns = envelope(payload)
        else:
            seq, pub_ns, t_ns = int(head[1]), int(head[2]), int(head[3])
        trigger = topic in _TRIGGERS
        if trigger or self.validate:
            msg, seq_d, pub_d = codec.decode(topic, payload)
            if (seq_d, pub_d, msg.t_ns) != (seq, pub_ns, t_ns):
                return "envelope fields out of order"
        ready = self._ready.get(topic, 0)
        if seq != ready:  # (the next one is neither held nor written: no check)
            if seq < 0 or seq in held:
                return f"duplicate seq {seq}" if seq >= 0 else "negative seq"
            if seq < ready:  # not held, so below the written ones (see _ready)
                if not self._is_lost(topic, seq):
                    return f"duplicate seq {seq}"
                self._late.setdefault(topic, set()).add(seq)  # late: its grant was written without it
                self.writer.write(topic, payload, max(pub_ns, self._now_ns))
                return None
        if trigger:
            bad = [k for k, v in msg.published.items() if not isinstance(k, str) or type(v) is not int or v < 0]
            if bad:
                return f"bad published counts for {bad[:3]}"
        held[seq] = (pub_ns, trigger, t_ns, topic, seq, payload)   # a batch entry, see _write_batch
        if seq == ready:  # advance the frontier past the held ones (_advance, inlined)
            seq += 1
            while seq in held:
                seq += 1
            self._ready[topic] = seq
        if trigger:
            self._triggers.append((msg.t_ns, dict(msg.published)))
            self._now_ns = max(self._now_ns, msg.t_ns)
            if topic == topics.RUN_END:
                self.run_end = msg
            self.max_pending = max(self.max_pending, len(self._triggers))
        if self._triggers:
            self._flush_ready()
        return None

    def _advance(self, topic: str, held: dict, seq: int) -> None:
        while seq in held:
            seq += 1
        self._ready[topic] = seq

    def _reject(self, topic: str, payload, reason: str) -> None:
        data = bytes(payload) if isinstance(payload, (bytes, bytearray, memoryview)) else repr(payload).encode()
        key = reason.split(":")[0] if not reason.startswith("duplicate") else "duplicate seq"
        self.rejected[key] = self.rejected.get(key, 0) + 1
        self.writer.write_rejected(self._now_ns, rejected_record(self._now_ns, topic, data, reason))

    # ------------------------------------------------------------------ batches
    def _complete(self, published: dict[str, int]) -> bool:
        ready = self._ready
        for topic, n in published.items():
            if n > ready.get(topic, 0):
                return False
        return True

    def _flush_ready(self, force: bool = False) -> None:
        while self._triggers:
            t_ns, published = self._triggers[0]
            if not (force or len(self._triggers) > MAX_PENDING_GRANTS or self._complete(published)):
                return
            self._triggers.popleft()
            self._write_batch(t_ns, published)

    def _is_lost(self, topic: str, seq: int) -> bool:
        return (any(lo <= seq < hi for lo, hi in self._lost.get(topic, ()))
                and seq not in self._late.get(topic, ()))

    def _write_batch(self, t_ns: int, published: dict[str, int]) -> None:
        # Entries (pub_ns, is_trigger, t_ns, topic, seq, payload) sort in the batch order: (topic, seq)
        # is unique in a batch, so the payloads are never compared.
        batch = []
        for topic, n in published.items():
            a = self._assigned.get(topic, 0)
            if n <= a:
                continue
            held = self._held.setdefault(topic, {})
            pop = held.pop
            if self._ready.get(topic, 0) >= n:  # all held
                batch += [pop(k) for k in range(a, n)]
            else:  # written without some (lost, or not in yet): MAX_PENDING_GRANTS or close
                found = [pop(k) for k in sorted(k for k in held if k < n)]
                batch += found
                if len(found) < n - a:
                    self._lost.setdefault(topic, []).append((a, n))
                self._advance(topic, held, n)
            self._assigned[topic] = n
        batch.sort()
        self.writer.write_batch(t_ns, batch)   # log time max(t_ns, pub_ns); (seq, pub_ns) read by _stage

    def _write_rest(self) -> None:
        """At close: grants still waiting, then messages no grant counted (the run did not end)."""
        self._flush_ready(force=True)
        rest = sorted((e[0], e[2], e[3], e[4], e[5]) for held in self._held.values() for e in held.values())
        for pub_ns, _, topic, _, payload in rest:
            self.writer.write(topic, payload, max(pub_ns, self._now_ns))
        self._held.clear()

    def has_all_counted(self) -> bool:
        """The RunEnd and every message it counts are in (and written)."""
        return self.run_end is not None and not self._triggers

    def pending(self) -> int:
        n = self._q.qsize() if self.threaded else 0
        self.peak_queue = max(self.peak_queue, n)
        return n

    def counts_match(self) -> bool:
        return self.run_end is not None and self.writer.counts == self.run_end.published

    def close(self, extra_metadata: dict | None = None, interrupted: str | None = None) -> dict:
        """Stop writing, add the count check as metadata, finish the file. Returns the check.

        ``interrupted``: why the recording stopped before the run's end (e.g. a signal); the
        check then says so.
        """
        if self.threaded:
            self._q.put(None)
            self._thread.join()
        if self.error is None:
            try:
                self._write_rest()
            except Exception as exc:  # noqa: BLE001 - finish the file anyway
                self.error = exc
        expected = self.run_end.published if self.run_end else {}
        written = dict(sorted(self.writer.counts.items()))
        diff = {t: {"published": expected.get(t, 0), "recorded": written.get(t, 0)}  # none without a RunEnd
                for t in sorted(set(expected) | set(written)) if self.run_end and expected.get(t, 0) != written.get(t, 0)}
        # An aborted run's RunEnd carries each participant's totals as of its last report (its
        # last time request): what it sent after that is in the log but not counted. Only fewer
        # messages than counted is a loss there (duplicates show as sequence gaps).
        after_report = {}
        if self.run_end and self.run_end.status != "completed":
            after_report = {t: d for t, d in diff.items() if d["recorded"] > d["published"]}
            diff = {t: d for t, d in diff.items() if t not in after_report}
        if self.run_end:
            status, reason = self.run_end.status, self.run_end.reason
        elif interrupted:
            status, reason = "interrupted", f"recording stopped before the run's end: {interrupted}"
        else:
            status, reason = "missing", "no RunEnd message was recorded"
        check = {
            "run_end_status": status,
            "run_end_reason": reason,
            "recorded": written,
            "published": dict(sorted(expected.items())),
            "differences": diff,
            "after_last_report": after_report,
            "sequence_gaps": self.writer.gaps,
            "rejected": dict(sorted(self.rejected.items())),
            "peak_queue": self.peak_queue,
            "peak_pending_grants": self.max_pending,
            "ok": bool(self.run_end) and not diff and not self.writer.gaps,
        }
        self.writer.add_metadata("count_check", {k: json.dumps(v) for k, v in check.items()})
        if extra_metadata:
            self.writer.add_metadata("run", extra_metadata)
        self.writer.close()
        if self.error:
            raise self.error
        return check


def describe_mismatch(check: dict) -> str:
    if check["ok"]:
        return "ok"
    if check["run_end_status"] in ("missing", "interrupted"):
        return f"no RunEnd message was recorded: the run did not finish ({check['run_end_reason']})"
    parts = [f"{t}: published {d['published']}, recorded {d['recorded']}" for t, d in check["differences"].items()]
    parts += check["sequence_gaps"]
    return "; ".join(parts[:6]) + (" ..." if len(parts) > 6 else "")
