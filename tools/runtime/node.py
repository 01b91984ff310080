"""Node runtime: wires one component to a bus and to the conservative time protocol.

This is the only place that knows how messages, counts and grants fit together; it is
used unchanged over the in-memory bus (one process) and over zenoh (three processes),
which is why both give the same messages.

Who answers: every grant names the participants that act on it (``ClockGrantMsg.participants``:
all of them but one that wakes only when due and has neither its time nor input that wakes
it, ``interfaces.component.wake_topics``); every participant receives every grant, in order,
and answers those that name it; the simulator waits for those answers only.

Delivery rule (what makes runs deterministic): at grant ``k`` a node delivers exactly the
messages counted in that grant's ``published`` totals (so messages sent by others during
step ``k`` wait for grant ``k + 1``, whatever the transport's timing), sorted by
``(t_ns, topic, seq)``. A node waits until it has *received* every counted message
before delivering: the counts turn "delivers every message stamped up to that time"
into a check, and a missing message into a loud error instead of a silent difference.

Frames: a node sends what it publishes in one step as one frame per topic (that step's
payloads, :mod:`interfaces.codec`), the message that ends its step (time request, grant or
run end) last, all handed to the bus at once (``publish_many`` where the bus has it: the
zenoh bus sends them as one bundle per receiver, :mod:`interfaces.bundle`); a receiver
checks and counts each message of a frame on its own (its seq), so the rule above is per
message, whatever the framing.

Driving: a node's loop may wait (``handle_grant``, ``SimNode.grant``: the waiter blocks
until the counted inputs are in), or a transport may call ``run_ready()`` after each
delivery, which does only what is ready and never waits (the zenoh processes do this on
their receiving thread, ``tools.runtime.processes``).

Bad input is refused, never fatal (behind the router's access control, which already keeps
everyone but a topic's owner off it): a payload that does not decode or names an unknown
topic, a seq received twice or implausibly far ahead, a frame too large or whose seqs do not
increase (refused whole; one bad line of a frame is refused alone), a message stamped after the grant
that delivers it, a grant out of sequence, a run end that does not close the grants
received, a time request for another grant or from another participant are counted and
published as events (``epg/<node>/event``) at the node's next step, in simulated time.
"""
from __future__ import annotations

import dataclasses
import threading
from collections import deque
from typing import Callable

import msgspec

from interfaces import bundle, codec, registry, topics
from interfaces.component import WorksAhead, input_topics
from interfaces.messages import ClockGrantMsg, EventMsg, RunEndMsg, TimeRequestMsg


class ProtocolError(RuntimeError):
    """The time protocol was broken (a bug or a lost message): the run must stop."""


Waiter = Callable[[Callable[[], bool], Callable[[], str]], None]


def immediate_waiter(predicate: Callable[[], bool], what: Callable[[], str]) -> None:
    """In-memory bus: delivery is synchronous, so anything awaited must already be there."""
    if not predicate():
        raise ProtocolError(f"in-process run: {what()} has not arrived (a node or bus bug)")


#: The messages that end a node's step: publishing one sends the step's frames, then it.
_STEP_ENDS = (TimeRequestMsg, ClockGrantMsg, RunEndMsg)


class _Counter:
    """Per-topic publish counter, and the step's frames.

    A node's messages of one step are held per topic (encoded, each with its own seq) and
    sent as one frame per topic (:mod:`interfaces.codec`), topics in the order of their
    first message, when the node publishes the message that ends its step (its time
    request, the grant or the run end, :data:`_STEP_ENDS`), which goes out last: one bus
    publication per topic and step instead of one per message.
    """

    def __init__(self, bus) -> None:
        self.bus = bus
        self._publish_many = getattr(bus, "publish_many", None)
        self.sent_total: dict[str, int] = {}
        #: Per topic, how many messages an earlier run of this process already published
        #: (a restarted participant re-lives its steps: those are counted, not sent again).
        self.already_sent: dict[str, int] = {}
        self._held: dict[str, list[bytes]] = {}
        #: Receivers whose frames of this step may wait for their next bundle (the simulator
        #: sets the participants its grant leaves out; a bus without ``publish_many`` ignores it).
        self.defer: tuple[str, ...] | list[str] = ()
        #: Receivers that get none of this step's frames (they have them: a committed
        #: provisional grant), and sections sent to one receiver alone (provisional grants).
        self.skip: tuple[str, ...] = ()
        self.direct: dict[str, list[tuple[str, bytes]]] = {}
        #: Set while a participant answers a chain of provisional grants: the steps' frames are
        #: kept and go out together at :meth:`release` (one bundle for the chain).
        self.hold = False
        self._kept: list[tuple[str, bytes]] = []

    def publish(self, msg, pub_ns: int) -> str:
        topic = registry.topic_of(msg)
        seq = self.sent_total.get(topic, 0)
        self.sent_total[topic] = seq + 1
        if seq >= self.already_sent.get(topic, 0):
            held = self._held.get(topic)
            if held is None:
                self._held[topic] = [codec.encode(msg, seq, pub_ns)]
            else:
                held.append(codec.encode(msg, seq, pub_ns))
        if type(msg) in _STEP_ENDS:
            self.flush()
        return topic

    def flush(self) -> None:
        """Send the held frames (topics in first-published order), or keep them while :attr:`hold`."""
        held, self._held = self._held, {}
        items = [(topic, frame) for topic, payloads in held.items() for frame in codec.frames(payloads)]
        if self.hold:
            self._kept += items
            return
        self._send(items)

    def release(self) -> None:
        """End :attr:`hold`: send the frames kept meanwhile, in order, as one publication."""
        self.hold = False
        items, self._kept = self._kept, []
        if items:
            self._send(items)

    def _send(self, items: list[tuple[str, bytes]]) -> None:
        if self._publish_many is not None:  # a transport that bundles a step's frames (tools.runtime.zenoh_bus)
            if self.skip or self.direct:
                self._publish_many(items, defer=self.defer, skip=self.skip, direct=self.direct)
            else:
                self._publish_many(items, defer=self.defer)
            return
        publish = self.bus.publish
        for topic, frame in items:
            publish(topic, frame)


#: A run end counting at most this many grants not yet received waits for them (else refused).
MAX_EARLY_END_GRANTS = 10_000
#: Seqs accepted ahead of the next one expected on a topic (a far-ahead seq is refused).
MAX_SEQ_AHEAD = 100_000
#: Anomaly events published per step at most (the rest are counted in one summary event).
MAX_EVENTS_PER_STEP = 20


class Anomalies:
    """Bad input a node refused (undecodable, unknown topic, duplicate, out of protocol).

    Counted per event id and queued as (event id, text); the node publishes them as
    events at its next step, in simulated time (a transport callback never publishes).
    """

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.counts: dict[str, int] = {}
        self._pending: list[tuple[str, str, str]] = []
        self._overflow = 0

    def add(self, event_id: str, text: str, severity: str = "warning") -> None:
        with self.lock:
            self.counts[event_id] = self.counts.get(event_id, 0) + 1
            if len(self._pending) < MAX_EVENTS_PER_STEP:
                self._pending.append((event_id, text[:300], severity))
            else:
                self._overflow += 1

    def events(self, t_ns: int, source: str) -> list[EventMsg]:
        """The queued anomalies as events stamped ``t_ns`` (and clears the queue)."""
        with self.lock:
            pending, overflow = self._pending, self._overflow
            self._pending, self._overflow = [], 0
        out = [EventMsg(t_ns=t_ns, source=source, severity=sev, event_id=e, text=txt) for e, txt, sev in pending]
        if overflow:
            out.append(EventMsg(t_ns=t_ns, source=source, severity="warning", event_id="input_refused_more",
                                text=f"{overflow} more refused inputs in this step (see the counts)"))
        return out


def _envelope_ok(msg, seq, pub_ns) -> bool:
    """A decoded message's envelope and time are plausible integers (seq >= 0)."""
    return type(seq) is int and seq >= 0 and type(pub_ns) is int and type(msg.t_ns) is int


def _decode(topic: str, payload: bytes, anomalies: Anomalies, expected: type | None = None):
    """(msg, seq, pub_ns), or None after recording why the payload was refused. Never raises."""
    try:
        registry.type_for_topic(topic)
    except (KeyError, TypeError):
        anomalies.add("input_unknown_topic", f"message on {topic!r}, a topic the schema does not know")
        return None
    try:
        msg, seq, pub_ns = codec.decode(topic, payload)
    except Exception as exc:  # noqa: BLE001 - any undecodable payload is refused, never fatal
        anomalies.add("input_undecodable", f"undecodable payload on {topic} ({type(exc).__name__}, "
                                           f"{len(payload)} bytes)")
        return None
    if (expected is not None and type(msg) is not expected) or not _envelope_ok(msg, seq, pub_ns):
        anomalies.add("input_undecodable", f"payload on {topic} with a bad envelope or time field")
        return None
    return msg, seq, pub_ns


def _decode_frame(topic: str, frame: bytes, anomalies: Anomalies) -> list | None:
    """The good messages of a frame as (msg, seq), in order, or None after recording why the
    whole frame was refused. Never raises.

    Each line is checked as a single payload is (:func:`_decode`): a bad line is refused and
    counted, the good ones are kept. Refused whole: a frame on an unknown topic, one larger
    than the codec's bounds, and one whose messages' seqs do not increase line by line (a
    publisher numbers a topic's messages in the order it frames them: only a forger mixes them).
    """
    try:
        items = codec.decode_frame(topic, frame)
    except codec.FrameError as exc:
        anomalies.add("input_bad_frame", f"frame on {topic} refused: {exc}")
        return None
    except codec.DecodeError:
        anomalies.add("input_unknown_topic", f"message on {topic!r}, a topic the schema does not know")
        return None
    except Exception as exc:  # noqa: BLE001 - any undecodable payload is refused, never fatal
        anomalies.add("input_undecodable", f"undecodable payload on {topic} ({type(exc).__name__}, "
                                           f"{len(frame)} bytes)")
        return None
    good = []
    last = -1
    for k, item in enumerate(items):
        if type(item) is not tuple:
            anomalies.add("input_undecodable", f"undecodable payload on {topic} ({type(item).__name__}, "
                                               f"line {k + 1} of {len(items)})")
            continue
        msg, seq, pub_ns = item
        if not _envelope_ok(msg, seq, pub_ns):
            anomalies.add("input_undecodable", f"payload on {topic} with a bad envelope or time field")
            continue
        if seq <= last:
            anomalies.add("input_bad_frame", f"frame of {len(items)} messages on {topic}: seq {seq} after {last} "
                                             f"(seqs must increase; the whole frame is refused)")
            return None
        last = seq
        good.append((msg, seq))
    return good


#: What :meth:`ParticipantNode._provisional_after` gives while a followed participant's answer is awaited.
_PARK = object()


def _counts_ok(counts) -> bool:
    return type(counts) is dict and all(type(k) is str and type(v) is int and v >= 0 for k, v in counts.items())


#: Provisional grants the simulator sends with a grant at most (a chain: each one holds only
#: if the one before it did); how many a participant keeps waiting at most.
MAX_PROVISIONAL = 8
#: A chain's provisional grants add at most this many bytes to the bundle: a bound, not a
#: tuning (a flight step is ~16 kB, so a chain of 8 is ~130 kB, which zenoh fragments across
#: its 64 KiB batches). A 48 KiB cap ended 936 of the default run's chains after 3 steps; with
#: this one, 8 interleaved pairs of 101-day zenoh runs: 3,507 round trips instead of 4,068,
#: the loop faster in 7 pairs of 8 (median -7 %).
MAX_PROVISIONAL_BYTES = 1 << 20
_encode_cond = msgspec.json.Encoder().encode
_decode_cond = msgspec.json.Decoder(dict).decode
_COND_FIELDS = ("step", "after", "next_min_ns", "next_max_ns")


def provisional_holds(cond: dict, req: TimeRequestMsg) -> bool:
    """Whether ``req``, a participant's answer to grant ``cond["after"]``, is the answer the
    provisional grant ``cond["step"]`` assumed, so that grant is the one the simulator issues
    next: ``req`` asks for exactly ``next_min_ns`` (when ``next_max_ns`` equals it: the
    participant's own time sets the grant), or for ``next_min_ns`` or later or for no time
    (``next_max_ns`` -1: another's time or the simulator's sets it), and it published nothing
    more on the topics another component consumes (``quiet``: its counts there), so no delta
    cycle follows. The simulator and the participant apply this one function to the same
    answer, so they agree on it."""
    if req.step != cond["after"]:
        return False
    n, lo, hi = req.next_t_ns, cond["next_min_ns"], cond["next_max_ns"]
    if not ((n < 0 or n >= lo) if hi < 0 else lo <= n <= hi):
        return False
    return all(req.sent_total.get(t, 0) == c for t, c in cond["quiet"].items())


def provisional_peer_holds(peer: dict, req: TimeRequestMsg) -> bool:
    """Whether ``req``, the answer of a participant that wakes only when due (the "peer") to
    the grant that started a chain, is the one the chain's provisional grant assumed (the
    ``peer`` part of its condition): for grant ``peer["step"]``, asking for no time or for a
    time after ``after_ns`` (the provisional grant's time: it neither names the peer nor comes
    earlier), and, on the topics another component consumes, publishing more (``loud`` 1: a
    delta cycle follows that grant, the chain's first provisional grant) or nothing more
    (``loud`` 0) than ``quiet``. The simulator and the participant apply this one function to the same answer."""
    if req.step != peer["step"] or req.participant != peer["name"]:
        return False
    n = req.next_t_ns
    if not (n < 0 or n > peer["after_ns"]):
        return False
    more = any(req.sent_total.get(t, 0) != c for t, c in peer["quiet"].items())
    return more == bool(peer["loud"])


_PEER_FIELDS = ("step", "after_ns", "loud")


def _cond_ok(cond) -> bool:
    if not (type(cond) is dict and all(type(cond.get(k)) is int for k in _COND_FIELDS)
            and type(cond.get("quiet")) is dict and _counts_ok(cond["quiet"])):
        return False
    if type(cond.get("delta", 0)) is not int:
        return False
    peer = cond.get("peer")
    return peer is None or (type(peer) is dict and type(peer.get("name")) is str
                            and all(type(peer.get(k)) is int for k in _PEER_FIELDS)
                            and type(peer.get("quiet")) is dict and _counts_ok(peer["quiet"]))


class _Inbox:
    """Received messages per topic, delivered in count-bounded, sorted batches.

    Transport callbacks (:meth:`put`) never raise: a payload that does not decode, a seq
    already received or delivered, or one implausibly far ahead is refused and counted
    in :attr:`anomalies`. Completeness is "every seq below the grant's count is here"
    (``contiguous``), so a stray far-ahead seq can never stand in for a missing one.
    """

    def __init__(self) -> None:
        self.lock = threading.Condition()
        #: Set while a node waits for counted inputs: only then does every arrival wake it
        #: (waking the main thread on each of ~1,000 fixes per grant cost GIL time).
        self.watching = False
        self.pending: dict[str, dict[int, object]] = {}
        self.contiguous: dict[str, int] = {}
        self.delivered: dict[str, int] = {}
        #: Per topic, the seqs restored from a run's history (``ParticipantNode.restore``): the
        #: simulator may still send them (frames it held for this participant's next grant),
        #: so a second copy of one of those is dropped without an event.
        self.restored: dict[str, int] = {}
        self.anomalies = Anomalies()

    def put(self, topic: str, payload: bytes, quiet_duplicates: bool = False) -> None:
        """Take a frame (one message or several, :func:`_decode_frame`); each message is checked
        on its own: a duplicate or far-ahead seq is refused, the frame's other messages kept."""
        got = _decode_frame(topic, payload, self.anomalies)
        if not got:
            return
        with self.lock:
            box = self.pending.setdefault(topic, {})
            nxt = start = self.contiguous.get(topic, 0)
            done = self.delivered.get(topic, 0)
            for msg, seq in got:
                if seq in box or seq < done or seq < nxt:
                    if not quiet_duplicates and seq >= self.restored.get(topic, 0):
                        self.anomalies.add("input_duplicate", f"{topic} seq {seq} received twice (refused)")
                    continue
                if seq >= nxt + MAX_SEQ_AHEAD:
                    self.anomalies.add("input_seq_far_ahead", f"{topic} seq {seq}, expected about {nxt} (refused)")
                    continue
                box[seq] = msg
                while nxt in box:
                    nxt += 1
            if nxt != start:
                self.contiguous[topic] = nxt
                if self.watching:
                    self.lock.notify_all()

    def complete(self, counts: dict[str, int], topics_: set[str]) -> bool:
        return all(self.contiguous.get(t, 0) >= counts.get(t, 0) for t in topics_)

    def missing(self, counts: dict[str, int], topics_: set[str]) -> str:
        gaps = [f"{t}: {self.contiguous.get(t, 0)}/{counts[t]}" for t in sorted(topics_)
                if self.contiguous.get(t, 0) < counts.get(t, 0)]
        return ", ".join(gaps)

    def take(self, counts: dict[str, int], now_ns: int | None = None) -> list:
        """The counted messages not yet delivered, sorted; one stamped after ``now_ns`` is refused."""
        batch = []
        with self.lock:
            for topic, box in self.pending.items():
                start = self.delivered.get(topic, 0)
                stop = min(counts.get(topic, 0), self.contiguous.get(topic, 0))
                for seq in range(start, stop):
                    msg = box.pop(seq)
                    if now_ns is not None and msg.t_ns > now_ns:
                        self.anomalies.add("input_from_the_future",
                                           f"{topic} seq {seq} stamped {msg.t_ns}, after the grant {now_ns} (refused)")
                        continue
                    batch.append((msg.t_ns, topic, seq, msg))
                if stop > start:
                    self.delivered[topic] = stop
        batch.sort()  # by (t_ns, topic, seq): (topic, seq) is unique, so messages are never compared
        return [e[3] for e in batch]


class ParticipantNode:
    """A flight or ground component on a bus, stepping on the simulator's grants."""

    def __init__(self, component, bus, waiter: Waiter = immediate_waiter, follows: tuple[str, ...] = ()) -> None:
        """``follows``: the participants whose answers this one is sent (over zenoh,
        ``tools.runtime.composition.followed_answers``), so that a chain of provisional grants
        may start at a grant that names them too (:func:`provisional_peer_holds`)."""
        self.component = component
        self.name = component.name
        self.bus = bus
        self.wait = waiter
        self.out = _Counter(bus)
        self.inbox = _Inbox()
        self.grants: deque = deque()
        self.run_end: RunEndMsg | None = None
        self.input_topics = set(input_topics(component))
        self._allowed_outputs = set(component.outputs) | {TimeRequestMsg}
        for t in sorted(self.input_topics):
            bus.subscribe(t, self.inbox.put)
        bus.subscribe(topics.CLOCK, self._on_clock)
        bus.subscribe(topics.RUN_END, self._on_run_end)
        self._provisional_topic = topics.PROVISIONAL.format(participant=self.name)
        bus.subscribe(self._provisional_topic, self._on_provisional)
        #: Provisional grants received (condition, sections), oldest first; see SimNode.
        self._provisional: deque = deque()
        self.provisional_taken = 0   # provisional grants this participant acted on
        #: The latest answer of each participant followed (see ``follows``).
        self._peer_answers: dict[str, TimeRequestMsg] = {}
        self._follows = frozenset(follows)
        self._peer_topics = {registry.topic_of(TimeRequestMsg(0, q, 0, 0, 0, {})): q for q in follows}
        for t in sorted(self._peer_topics):
            bus.subscribe(t, self._on_peer_answer)
        #: This participant's answer whose provisional successor waits for a followed one's answer.
        self._parked: TimeRequestMsg | None = None
        self._reset = False
        self._last_update_ns: int | None = None
        self._next_wakeup: int | None = None
        self._grants_in = 0
        self._last_grant: ClockGrantMsg | None = None
        self._request_topic = registry.topic_of(TimeRequestMsg(0, self.name, 0, 0, 0, {}))
        self._rejoin: tuple[int, str] | None = None
        self._handled = 0   # grants naming this participant handled so far (its answers)
        self._restored_grants = 0   # grants taken from a run's history (restore)
        self._early_ends: list[RunEndMsg] = []

    def _on_clock(self, topic: str, payload: bytes) -> None:
        """Take a grant (queued when it names this participant); one out of sequence (a step or
        a time already granted) is refused. Every grant is received, in step order."""
        got = _decode(topic, payload, self.inbox.anomalies, ClockGrantMsg)
        if got is None:
            return
        with self.inbox.lock:
            self._take_grant(got[0])

    def _take_grant(self, g: ClockGrantMsg) -> None:
        """Queue a grant (with ``inbox.lock`` held), or refuse it (see :meth:`_on_clock`)."""
        if type(g.step) is int and g.step < self._restored_grants:
            return  # restored from the history; the simulator held it for this participant's next grant
        why = self._grant_refusal(g)
        if why:
            self.inbox.anomalies.add("grant_refused", f"grant step {g.step} at {g.t_ns}: {why} (refused)")
            return
        self._grants_in += 1
        self._last_grant = g
        if self.name in g.participants:
            self.grants.append(g)
        for early in [e for e in self._early_ends if e.steps == self._grants_in]:
            self._early_ends.remove(early)
            self._judge_run_end(early)
        self.inbox.lock.notify_all()

    def _grant_refusal(self, g: ClockGrantMsg) -> str:
        if not _counts_ok(g.published):
            return "its counts are not topic: integer"
        if type(g.participants) is not list or not all(type(p) is str for p in g.participants):
            return "its participants are not a list of names"
        if g.step != self._grants_in:
            return f"expected step {self._grants_in}"
        last = self._last_grant
        if last is None:
            return "" if g.epoch_ns == g.t_ns <= g.end_ns else "the first grant must be at the epoch"
        if (g.epoch_ns, g.end_ns) != (last.epoch_ns, last.end_ns):
            return "epoch or end differ from the first grant's"
        if not last.t_ns <= g.t_ns <= g.end_ns:
            return f"time before the last grant {last.t_ns} or after the end"
        return ""

    def _on_run_end(self, topic: str, payload: bytes) -> None:
        """The run end; refused unless it closes the grants received (its steps and time)."""
        got = _decode(topic, payload, self.inbox.anomalies, RunEndMsg)
        if got is None:
            return
        end = got[0]
        with self.inbox.lock:
            if type(end.steps) is int and self._grants_in < end.steps <= self._grants_in + MAX_EARLY_END_GRANTS \
                    and len(self._early_ends) < 4:
                # Grants still on their way (on plain keys each key has its own receiving
                # thread, so a run end can overtake the last grants): judged when they are in.
                self._early_ends.append(end)
                return
            self._judge_run_end(end)

    def _judge_run_end(self, end: RunEndMsg) -> None:
        """Take the run end, or refuse it (with ``inbox.lock`` held)."""
        last = self._last_grant
        ok = (self.run_end is None and end.status in ("completed", "aborted") and end.steps == self._grants_in
              and (last.t_ns if last else end.t_ns) == end.t_ns and _counts_ok(end.published))
        if not ok:
            why = ("the run had ended already" if self.run_end is not None
                   else f"{self._grants_in} grants were received")
            self.inbox.anomalies.add("run_end_refused", f"run end after {end.steps} steps at {end.t_ns}, but "
                                     f"{why} (refused)")
            return
        self.run_end = end
        self.inbox.lock.notify_all()

    def restore(self, history: list[tuple[str, bytes]]) -> dict[str, int]:
        """Rebuild a restarted participant from the run's history (the recorder's copy).

        ``history``: (topic, frame) in arrival order (a frame: one payload or several). Every grant issued so far is
        queued again with the inputs it counts, so the main loop re-lives each step: the
        component is deterministic (same inputs, same seeded generator), so it ends in the
        state it had. What this participant published before (its outputs and time
        requests in the history) is counted but not sent again; the first grant it had not
        answered is answered normally: the participant rejoins there. Returns what was
        restored (grants, inputs, own messages).
        """
        own = {}
        n_inputs = 0
        grants = []
        for topic, payload in history:
            if topic in self.input_topics:
                self.inbox.put(topic, payload, quiet_duplicates=True)
                n_inputs += codec.frame_len(payload)
            elif topic == topics.CLOCK:
                grants.append(payload)
            elif topic.startswith(f"epg/{self.name}/") or topic == self._request_topic:
                own[topic] = own.get(topic, 0) + codec.frame_len(payload)
        self.out.already_sent = own
        self.inbox.restored = dict(self.inbox.contiguous)
        for payload in grants:
            self._on_clock(topics.CLOCK, payload)
        self._restored_grants = self._grants_in
        answered = own.get(self._request_topic, 0)
        if grants:
            at = self.grants[answered].step if answered < len(self.grants) else self._grants_in
            self._rejoin = (answered, f"{self.name} restarted: re-lived {answered} answered grants from "
                                      f"{n_inputs} recorded inputs; rejoined at grant {at}")
        return {"grants": len(grants), "answered": answered, "inputs": n_inputs, "own": sum(own.values())}

    def run_ready(self) -> bool:
        """Handle, in order, every queued grant whose counted inputs are all here (a transport
        that runs the node on its receiving thread calls this after each delivery); True once
        the run end is in and no grant is left."""
        if self._parked is not None:
            self._resume_parked()
        grants = self.grants
        while grants:
            g = grants[0]
            if not self.inbox.complete(g.published, self.input_topics):
                return False
            grants.popleft()
            self.handle_grant(g)
        return self.run_end is not None

    def handle_grant(self, grant: ClockGrantMsg) -> None:
        if not self._reset:
            self.component.reset(grant.epoch_ns)
            self._reset = True
        counts = grant.published
        self.wait(lambda: self.inbox.complete(counts, self.input_topics),
                  lambda: f"{self.name}: inputs of grant {grant.step} ({self.inbox.missing(counts, self.input_topics)})")
        batch = self.inbox.take(counts, grant.t_ns)
        for msg in batch:
            self.component.on_message(msg)
        if batch or grant.t_ns != self._last_update_ns:
            outputs = self.component.update(grant.t_ns)
            self._last_update_ns = grant.t_ns
            self._next_wakeup = self.component.next_wakeup_ns()
        else:
            # A delta cycle with nothing new for this component: it already acted at this time.
            outputs = []
        for msg in outputs:
            if type(msg) not in self._allowed_outputs:
                raise ProtocolError(f"{self.name} produced {type(msg).__name__}, not among its declared outputs")
            if msg.t_ns > grant.t_ns:
                raise ProtocolError(f"{self.name} stamped a {type(msg).__name__} at {msg.t_ns} > grant {grant.t_ns}")
            self.out.publish(msg, grant.t_ns)
        if self._rejoin is not None and self._handled >= self._rejoin[0]:
            # Told once, at the first step this process answers itself.
            self.out.publish(EventMsg(t_ns=grant.t_ns, source=self.name, severity="info", event_id="restarted",
                                      text=self._rejoin[1]), grant.t_ns)
            self._rejoin = None
        if self._rejoin is None:  # (not while re-living answered steps: those publish nothing new)
            for ev in self.inbox.anomalies.events(grant.t_ns, self.name):
                self.out.publish(ev, grant.t_ns)
        nxt = self._next_wakeup
        topic = registry.topic_of(TimeRequestMsg(0, self.name, 0, 0, 0, {}))
        total = dict(self.out.sent_total)
        total[topic] = total.get(topic, 0) + 1
        req = TimeRequestMsg(t_ns=grant.t_ns, participant=self.name, step=grant.step,
                             next_t_ns=-1 if nxt is None else int(nxt), sent=len(outputs), sent_total=total)
        self._handled += 1
        nxt = self._provisional_after(req)
        if nxt is not None:
            self.out.hold = True    # this step's frames wait for the provisional step's: one bundle
        self.out.publish(req, grant.t_ns)
        if nxt is _PARK:
            self._parked = req      # until the followed one's answer is here (run_ready)
            self._resume_parked()
        else:
            self._go_on(nxt, req)

    def _resume_parked(self) -> None:
        """Go on from the answer parked for a followed participant's answer, once that is here:
        act on the provisional grant if both answers meet its condition, else send the answers
        held (the simulator then grants as usual)."""
        req = self._parked
        nxt = self._provisional_after(req)
        if nxt is _PARK:
            return
        self._parked = None
        self._go_on(nxt, req)

    def _go_on(self, nxt, req: TimeRequestMsg) -> None:
        """After answering with ``req``: act on the provisional grant ``nxt`` (condition and
        sections), or, when there is none or it does not fit, send the answers held."""
        if nxt is None or not self._act_on_provisional(*nxt, req):
            if self.out.hold:
                self.out.release()

    # ---------------------------------------------------------------- provisional grants
    def _on_provisional(self, topic: str, payload: bytes) -> None:
        """Keep a provisional grant the simulator sent this participant (:class:`SimNode`): a
        nested bundle of its condition, the step's frames this participant takes, and the grant.
        It is acted on only if this participant's answer to the grant before meets the
        condition (:func:`provisional_holds`); a malformed one is refused (counted, an event)."""
        try:
            sections = bundle.unpack(payload)
            if len(sections) < 2 or sections[0][0] != self._provisional_topic or sections[-1][0] != topics.CLOCK:
                raise ValueError("not a condition, frames and a grant")
            cond = _decode_cond(sections[0][1])
            if not _cond_ok(cond):
                raise ValueError("a malformed condition")
        except (bundle.BundleError, msgspec.DecodeError, ValueError) as exc:
            self.inbox.anomalies.add("input_bad_provisional", f"provisional grant on {topic} refused: {exc}")
            return
        with self.inbox.lock:
            if len(self._provisional) < MAX_PROVISIONAL:
                self._provisional.append((cond, sections[1:]))

    def _on_peer_answer(self, topic: str, payload: bytes) -> None:
        """Keep the latest answer of a participant followed (see ``follows``); one on another's
        topic is refused (counted, an event). Only a provisional grant's condition reads it."""
        got = _decode(topic, payload, self.inbox.anomalies, TimeRequestMsg)
        if got is None:
            return
        r = got[0]
        if self._peer_topics.get(topic) != r.participant or not _counts_ok(r.sent_total):
            self.inbox.anomalies.add("input_bad_answer", f"answer of {r.participant} on {topic} refused")
            return
        with self.inbox.lock:
            self._peer_answers[r.participant] = r

    def _provisional_after(self, req: TimeRequestMsg):
        """The provisional grant that follows the grant ``req`` answers, if ``req`` meets its
        condition, else None (and the provisional grants waiting are dropped: a chain holds
        only as long as each answer is the assumed one). Never while a restarted participant
        re-lives its steps. :data:`_PARK` while the condition names a followed participant's
        answer that is not here yet (``req`` meeting its own part)."""
        with self.inbox.lock:
            q = self._provisional
            while q and q[0][0]["step"] <= req.step:
                q.popleft()
            if not q:
                return None
            cond, sections = q[0]
            if self._rejoin is not None or not provisional_holds(cond, req):
                q.clear()
                return None
            peer = cond.get("peer")
            if peer is not None:
                if peer["name"] not in self._follows:
                    q.clear()
                    return None
                got = self._peer_answers.get(peer["name"])
                if got is None or got.step < peer["step"]:
                    return _PARK
                if not provisional_peer_holds(peer, got):
                    q.clear()
                    return None
            q.popleft()
            return cond, sections

    def _act_on_provisional(self, cond: dict, sections: list, req: TimeRequestMsg) -> bool:
        """Take a provisional grant whose condition ``req`` met: its frames into the inbox and
        its grant, completed with this participant's own counts (``req``'s, what the
        simulator's grant will carry), into the queue; False if it does not fit (then
        nothing is taken)."""
        got = _decode(topics.CLOCK, sections[-1][1], self.inbox.anomalies, ClockGrantMsg)
        if got is None:
            return False
        g = got[0]
        if (g.step, g.t_ns, g.participants) != (cond["step"], cond["next_min_ns"], [self.name]) \
                or not _counts_ok(g.published):
            self.inbox.anomalies.add("input_bad_provisional", f"provisional grant {g.step} does not match its "
                                                              f"condition (refused)")
            return False
        published = dict(g.published)
        published.update(req.sent_total)
        if "peer" in cond:   # the followed one's counts as its answer gave them (the simulator's too)
            published.update(self._peer_answers[cond["peer"]["name"]].sent_total)
        g = dataclasses.replace(g, published=published)
        for topic, frame in sections[:-1]:
            self.inbox.put(topic, frame)
        with self.inbox.lock:
            self._take_grant(g)
            taken = bool(self.grants) and self.grants[-1] is g
        if taken and not self.inbox.complete(g.published, self.input_topics):
            # (a simulator bug: an input it counts is not among the frames) the answers held so far go
            # now, so the simulator is not kept waiting; the grant is handled once its inputs come
            self.inbox.anomalies.add("input_bad_provisional", f"provisional grant {g.step} lacks inputs it counts")
            self.out.release()
        self.provisional_taken += taken
        return taken


class TimeMaster:
    """Chooses the next grant (pure logic; the simulator's half of the protocol).

    Next grant = the earliest of every participant's requested time, the simulator's own
    next event and the end of the run; the same time again (a delta cycle) when a
    participant published, in the step just finished, something another component
    consumes, so that component sees it at once (telemetry only the log reads needs no
    cycle). Requests in the past are a participant bug and stop the run.
    """

    MAX_DELTA_CYCLES = 200

    def __init__(self, epoch_ns: int, end_ns: int) -> None:
        self.epoch_ns = epoch_ns
        self.end_ns = end_ns
        self.now_ns: int | None = None
        self.deltas = 0

    def next_time(self, requests: list[TimeRequestMsg], own_next_ns: int | None, delta: bool = False) -> int:
        """The next grant; ``delta``: a participant published something another component consumes."""
        if self.now_ns is None:
            self.now_ns = self.epoch_ns
            return self.now_ns
        now = self.now_ns
        if delta:
            self.deltas += 1
            if self.deltas > self.MAX_DELTA_CYCLES:
                raise ProtocolError(f"more than {self.MAX_DELTA_CYCLES} delta cycles at t={now}: participants keep replying to each other")
            return now
        self.deltas = 0
        candidates = [self.end_ns]
        if own_next_ns is not None:
            candidates.append(own_next_ns)
        for r in requests:
            if r.next_t_ns >= 0:
                if r.next_t_ns < now:
                    raise ProtocolError(f"{r.participant} asked for t={r.next_t_ns}, before the current grant {now}")
                candidates.append(r.next_t_ns)
        t = min(candidates)
        if t == now:
            # Asking for "now" again without sending anything would spin: move on.
            later = [c for c in candidates if c > now]
            t = min(later) if later else self.end_ns
        self.now_ns = max(t, now)
        return self.now_ns


@dataclasses.dataclass
class _Provisional:
    """A provisional grant the simulator sent (see :class:`SimNode`): what committing it takes."""

    step: int
    t_ns: int
    to: tuple[str, ...]
    cond: dict
    msgs: list                        # the simulator's messages of the step (update's, object for object)
    nested: bytes                     # what was sent: condition, frames, grant (interfaces.bundle)


class SimNode:
    """The simulator on a bus: master of simulated time, publisher of the truth.

    Provisional grants (over a transport that can send one receiver sections of its own,
    ``bus.direct_sections``; given ``provisional_periods``, which the zenoh simulator process
    passes unless ``EPG_PROVISIONAL_GRANTS=0``, ``tools.runtime.processes``): when a grant names one
    participant alone, the simulator sends it, in the same bundle, up to
    :data:`MAX_PROVISIONAL` grants (:data:`MAX_PROVISIONAL_BYTES` at most) that would follow if that participant's answers were the
    assumed ones: the first at the time the participant asked for last if it is still
    ahead, each next one a period after the one before (its telemetry cadence: where most of
    its grants fall), or at the earlier time someone else is due; each with the step's
    messages the participant takes (held messages of the truth, ``preview``: nothing is
    released) and a condition (:func:`provisional_holds`). The participant acts on each in
    turn while its answer to the grant before meets the condition, and sends all its
    answers in one bundle; the simulator commits, in order, each provisional grant that was
    answered (it checks the condition again, then issues that very grant: the truth's
    ``update`` gives the previewed messages, encoded to the same bytes, and the grant is the
    one the participant completed with its own counts) and drops the rest. Every logged
    message is the one of a run without them, bit for bit (the recorder gets a step only
    when it is committed); each provisional grant taken saves a round trip.

    A grant that also names a participant the first one follows (``follows``: one that wakes
    only when due, whose answers it is sent) carries a chain too: each step's condition then
    also names that one's answer to the grant (:func:`provisional_peer_holds`), the first step
    being the delta cycle that follows when the simulator guessed that answer publishes
    something consumed (a contact's uplink); the participant holds its answer until the
    followed one's is in, then checks both.
    """

    def __init__(self, simulator, bus, participants: list[str], epoch_ns: int, end_ns: int,
                 heartbeat_ns: int, waiter: Waiter = immediate_waiter, consumed_topics: set[str] | None = None,
                 wake_topics: dict[str, frozenset[str] | None] | None = None,
                 provisional_periods: dict[str, int] | None = None,
                 inputs_of: dict[str, set[str]] | None = None,
                 follows: dict[str, tuple[str, ...]] | None = None) -> None:
        """``consumed_topics``: every topic some component takes as input (None: every topic).
        Only new messages on these topics call for a delta cycle. ``wake_topics``: per
        participant, the topics that call for its grant when it wakes only when due
        (``interfaces.component.wake_topics``); a participant it lacks or maps to None is
        named in every grant. ``provisional_periods``: per participant, the period (ns) of
        its provisional grants (a guess of its next time: it changes no message, only how
        many provisional grants hold), with ``inputs_of`` (per participant, its input
        topics); None: no provisional grants. ``follows``: per participant, those whose answers
        it is sent (``composition.followed_answers``): a grant that names it and them may start
        its chain, conditioned on their answers too (:func:`provisional_peer_holds`)."""
        self._follows = {p: tuple(v) for p, v in (follows or {}).items()}
        self._followed = frozenset(q for v in self._follows.values() for q in v)
        #: Per followed participant, whether its last answer published on a consumed topic (the
        #: guess of whether its next one will: a contact's uplink follows its quiet start).
        self._last_loud: dict[str, bool] = {}
        #: Per (followed participant, whether its answer was loud), how far ahead its last such answer
        #: asked for its next time (ns; the guess of how far a chain after its grant may reach).
        self._ahead: dict[tuple[str, bool], int] = {}
        self._periods = dict(provisional_periods or {}) if getattr(bus, "direct_sections", False) else {}
        self._inputs_of = {p: set(v) for p, v in (inputs_of or {}).items()}
        self._chain: deque[_Provisional] = deque()
        self._prov_answers: dict[int, TimeRequestMsg] = {}
        self.provisional_sent = 0
        self.provisional_committed = 0
        self.sim = simulator
        #: (a runtime-checkable Protocol's isinstance costs ~10 us: asked once, not every grant)
        self._works_ahead = isinstance(simulator, WorksAhead)
        self.wake_topics = {p: (wake_topics or {}).get(p) for p in participants}
        #: The participants the current grant names (who must answer it).
        self.addressed: tuple[str, ...] = tuple(participants)
        self._counts_at_grant: dict[str, dict[str, int]] = {p: {} for p in participants}
        self._end_granted = False
        self.consumed_topics = consumed_topics
        self.bus = bus
        self.participants = list(participants)
        self.wait = waiter
        self.out = _Counter(bus)
        self.inbox = _Inbox()
        self.master = TimeMaster(epoch_ns, end_ns)
        self.epoch_ns, self.end_ns, self.heartbeat_ns = epoch_ns, end_ns, heartbeat_ns
        self.requests: dict[str, TimeRequestMsg] = {}
        self.totals: dict[str, dict[str, int]] = {p: {} for p in participants}
        self.step_no = 0
        self.input_topics = set(input_topics(simulator))
        self.request_topics = {registry.topic_of(TimeRequestMsg(0, p, 0, 0, 0, {})): p for p in participants}
        for t in sorted(self.input_topics):
            bus.subscribe(t, self.inbox.put)
        for t in sorted(self.request_topics):
            bus.subscribe(t, self._on_request)
        self._pending_requests: dict[str, TimeRequestMsg] = {}
        self.delta = False
        self.finished = False
        self.sim.reset(epoch_ns)

    def _on_request(self, topic: str, payload: bytes) -> None:
        """A participant's answer to the current grant; anything else is refused with an event:
        a request on another's topic, for a grant already answered or not yet issued, or one
        claiming counts on topics the participant does not own."""
        got = _decode(topic, payload, self.inbox.anomalies, TimeRequestMsg)
        if got is None:
            return
        r = got[0]
        with self.inbox.lock:
            step = self.step_no - 1
            why = ""
            provisional = False
            if self.request_topics.get(topic) != r.participant:
                why = f"on {topic}, not {r.participant}'s request topic"
            elif r.step != step and any(c.step == r.step and c.to == (r.participant,) for c in self._chain):
                provisional = True   # an answer to a provisional grant (kept until it is committed)
                if r.step in self._prov_answers:
                    why = "a second answer to the same provisional grant"
            elif r.step != step:
                why = f"for grant {r.step}, the current grant is {step}"
            elif r.participant not in self.addressed:
                why = f"grant {step} does not name {r.participant}"
            elif not provisional and r.participant in self._pending_requests \
                    and self._pending_requests[r.participant].step == step:
                why = "a second answer to the same grant"
            if not why and not (_counts_ok(r.sent_total) and all(self._owns(r.participant, t) for t in r.sent_total)):
                why = "its counts name topics the participant does not own"
            if why:
                self.inbox.anomalies.add("request_refused", f"time request from {r.participant}: {why} (refused)")
                return
            if provisional:
                self._prov_answers[r.step] = r
                return
            self._pending_requests[r.participant] = r
            self.inbox.lock.notify_all()

    def _owns(self, participant: str, topic: str) -> bool:
        return topic.startswith(f"epg/{participant}/") or self.request_topics.get(topic) == participant

    def _requests_in(self, step: int) -> bool:
        return all(p in self._pending_requests and self._pending_requests[p].step == step for p in self.addressed)

    def _addressed_at(self, t: int, published: dict[str, int], not_due: tuple[str, ...] = ()) -> tuple[str, ...]:
        """Who the grant at ``t`` names: every participant at the first grant and at the first
        grant at the end; else each one granted every step, and each one that wakes only when
        due whose requested time ``t`` is (``not_due``: those whose next answer is assumed to
        ask for a later time) or that has new messages on its wake topics."""
        if self.step_no == 0 or (t >= self.end_ns and not self._end_granted):
            return tuple(self.participants)
        out = []
        for p in self.participants:
            wake = self.wake_topics[p]
            if wake is None:
                out.append(p)
                continue
            r = self.requests.get(p) if p not in not_due else None
            if r is not None and 0 <= r.next_t_ns <= t:
                out.append(p)
                continue
            last = self._counts_at_grant[p]
            if any(published.get(k, 0) > last.get(k, 0) for k in wake):
                out.append(p)
        return tuple(out)

    def _published(self, totals: dict[str, dict[str, int]] | None = None) -> dict[str, int]:
        """Every publisher's totals: ours, and each participant's (``totals``: other than those
        collected so far, e.g. the answers waiting to be collected)."""
        totals = self.totals if totals is None else totals
        total = dict(self.out.sent_total)
        for p in self.participants:
            total.update(totals[p])
        return total

    def _own_next(self, now: int | None = None) -> int:
        """The simulator's next time after ``now`` (default: the current grant): its heartbeat
        or its component's next event."""
        if now is None:
            now = self.master.now_ns if self.master.now_ns is not None else self.epoch_ns
        beat = self.epoch_ns + ((now - self.epoch_ns) // self.heartbeat_ns + 1) * self.heartbeat_ns
        ev = self.sim.next_wakeup_ns()
        return beat if ev is None else min(beat, ev)

    def ready(self) -> bool:
        """Whether :meth:`collect` would not wait: every participant answered the last grant
        and every message their answers count is here (true before the first grant)."""
        if self.step_no == 0:
            return True
        with self.inbox.lock:
            if not self._requests_in(self.step_no - 1):
                return False
            answers = {p: self._pending_requests[p].sent_total for p in self.addressed}
            counts = self._published({**self.totals, **answers})
        return self.inbox.complete(counts, self.input_topics)

    def run_ready(self) -> bool:
        """Issue grants for as long as the answers to the last one are all here (a transport
        that runs the node on its receiving thread calls this after each delivery); True
        once the run has ended."""
        while not self.finished:
            if not self.ready():
                return False
            if self.grant() is None:
                return True
        return True

    def collect(self) -> None:
        """Wait for the answers of the participants the last grant named, and their messages."""
        step = self.step_no - 1
        self.wait(lambda: self._requests_in(step),
                  lambda: f"time requests for grant {step} from {', '.join(self.addressed) or 'nobody'}")
        with self.inbox.lock:
            answers = {p: self._pending_requests[p] for p in self.addressed}
        self.requests.update(answers)   # (the others' latest requests stand)
        self.delta = False
        for p, r in answers.items():
            before = self.totals[p]
            loud = any(n > before.get(t, 0) for t, n in r.sent_total.items()
                       if (self.consumed_topics is None or t in self.consumed_topics))
            if p in self._followed:   # (what a chain after its grants guesses)
                self._last_loud[p] = loud
                if r.next_t_ns >= 0:
                    self._ahead[(p, loud)] = r.next_t_ns - r.t_ns
            self.delta |= loud
            self.totals[p] = dict(r.sent_total)
        counts = self._published()
        self.wait(lambda: self.inbox.complete(counts, self.input_topics),
                  lambda: f"sim inputs after grant {step} ({self.inbox.missing(counts, self.input_topics)})")
        for msg in self.inbox.take(counts, self.master.now_ns):
            self.sim.on_message(msg)

    def grant(self) -> ClockGrantMsg | None:
        """Advance the truth to the next grant and publish it; None once the run has ended."""
        if self.step_no > 0:
            self.collect()
            if self.master.now_ns >= self.end_ns and not self.delta:
                self.finish("completed", "reached the scenario end")
                return None
        prov = self._provisional_answered()
        t = self.master.next_time(list(self.requests.values()), self._own_next(), self.delta)
        if prov is None:
            for msg in self.sim.update(t):
                self.out.publish(msg, t)
            for ev in self.inbox.anomalies.events(t, "sim"):
                self.out.publish(ev, t)
        else:
            # Committing: the step the participant already acted on (the same messages, so the
            # same bytes; the anomaly events wait for the next step that is not provisional).
            msgs = self.sim.update(t) if t == prov.t_ns else None
            if msgs is None or len(msgs) != len(prov.msgs) or any(a is not b for a, b in zip(msgs, prov.msgs)):
                raise ProtocolError(f"provisional grant {prov.step} at {prov.t_ns} was answered, but the grant is at "
                                    f"{t} or the simulator's messages differ")
            for msg in msgs:
                self.out.publish(msg, t)
        clock_topic = topics.CLOCK
        published = self._published()
        published[clock_topic] = published.get(clock_topic, 0) + 1
        to = self._addressed_at(t, published)
        if prov is not None and to != prov.to:
            raise ProtocolError(f"provisional grant {prov.step} named {prov.to}, the grant names {to}")
        if t >= self.end_ns:
            self._end_granted = True
        for p in to:
            self._counts_at_grant[p] = published
        g = ClockGrantMsg(t_ns=t, step=self.step_no, epoch_ns=self.epoch_ns, end_ns=self.end_ns, published=published,
                          participants=list(to))
        chain = self._build_chain(g) if prov is None else []
        with self.inbox.lock:
            self.step_no += 1  # before the grant goes out: its answers may come back at once
            self.addressed = to
            if prov is not None:   # its answer came with the one before
                r = self._prov_answers.pop(prov.step)
                self._pending_requests[r.participant] = r
            self._chain.extend(chain)
        # Those the grant leaves out need none of this step's frames yet: a bus that can
        # (tools.runtime.zenoh_bus) sends theirs with their next grant, saving a wake-up.
        self.out.defer = [p for p in self.participants if p not in to]
        self.out.skip = prov.to if prov is not None else ()
        if chain:
            self.out.direct = {chain[0].to[0]: [(topics.PROVISIONAL.format(participant=chain[0].to[0]), c.nested)
                                                for c in chain]}
            self.provisional_sent += len(chain)
        try:
            self.out.publish(g, t)
        finally:
            self.out.defer, self.out.skip, self.out.direct = (), (), {}
        # Integrate ahead while the participants work on this grant (the same in every
        # transport, so the truth is too): the protocol's optional work-ahead hook.
        if self._works_ahead:
            self.sim.precompute(self.end_ns)
        return g

    def _provisional_answered(self) -> _Provisional | None:
        """The provisional grant to commit now (the next one, answered), or None, dropping the
        chain: its participant did not act on it. Raises :class:`ProtocolError` when it was
        answered though the answer before does not meet its condition (the two ends disagree)."""
        with self.inbox.lock:
            head = self._chain[0] if self._chain else None
            if head is None or head.step != self.step_no or head.step not in self._prov_answers:
                self._chain.clear()
                self._prov_answers.clear()
                return None
            self._chain.popleft()
        peer = head.cond.get("peer")
        if self.delta != bool(head.cond.get("delta", 0)) or not provisional_holds(head.cond, self.requests[head.to[0]]) \
                or (peer is not None and not provisional_peer_holds(peer, self.requests[peer["name"]])):
            raise ProtocolError(f"{head.to[0]} answered provisional grant {head.step}, but its answer to grant "
                                f"{head.step - 1} does not meet the condition")
        self.provisional_committed += 1
        return head

    def _build_chain(self, g: ClockGrantMsg) -> list[_Provisional]:
        """The provisional grants to send with grant ``g`` (see the class), possibly none: only
        when ``g`` names one participant with a period (and at most one other, which it
        follows: its answer joins each step's condition), before the end, while the truth can
        preview the steps (integrated, nothing but held messages) and nobody else is due.
        Only the messages that participant takes are encoded here (kept prepared: the
        commit encodes the step as any step, to the same bytes)."""
        if not self._periods or g.t_ns >= self.end_ns or self.consumed_topics is None:
            return []
        p = next((q for q in g.participants if q in self._periods), None)
        if p is None:
            return []
        # Others the grant names: only one p follows (it checks that one's answer itself).
        peers = tuple(q for q in g.participants if q != p)
        if len(peers) > 1 or any(q not in self._follows.get(p, ()) for q in peers):
            return []
        peer = peers[0] if peers else None
        period, inputs = self._periods.get(p), self._inputs_of.get(p)
        preview = getattr(self.sim, "preview", None)
        if not period or inputs is None or preview is None or self.sim.next_wakeup_ns() is not None:
            return []
        for q in self.participants:   # one who wakes on what p publishes may be named after p's answer
            if q != p and (self.wake_topics[q] is None or any(self._owns(p, k) for k in self.wake_topics[q])):
                return []
        others = [r.next_t_ns for q, r in self.requests.items() if q != p and q not in peers and r.next_t_ns >= 0]
        # The peer's answer: a delta cycle guessed when its last one was quiet (a contact's
        # uplink follows its quiet start), its next time as far ahead as its last such answer
        # asked (the chain stops short of it; it is a condition of every step all the same).
        loud = peer is not None and not self._last_loud.get(peer, True)
        reach = self.end_ns if peer is None or (peer, loud) not in self._ahead else g.t_ns + self._ahead[(peer, loud)]
        times: list[tuple[int, bool]] = [(g.t_ns, False)] if loud else []   # (time, set by p's own time)
        t_prev = g.t_ns
        # p's guessed times: the one it asked for last if still ahead (a grant someone else
        # was due at rarely moves it), then one period after each
        standing = self.requests[p].next_t_ns if p in self.requests else -1
        while len(times) < MAX_PROVISIONAL:
            guess = standing if len(times) == loud and standing > t_prev else t_prev + period
            due = min([self.end_ns, self._own_next(t_prev), *others])
            t = min(guess, due)
            if t >= self.end_ns or t <= t_prev or t >= reach:
                break
            times.append((t, guess < due))
            t_prev = t
        msgs = None
        while times and (msgs := preview(times[-1][0])) is None:
            times.pop()   # the truth is not integrated that far yet
        if not times:
            return []
        quiet = {k: self.totals[p].get(k, 0) for k in sorted(self.consumed_topics) if self._owns(p, k)}
        peer_quiet = {} if peer is None else {k: self.totals[peer].get(k, 0) for k in sorted(self.consumed_topics)
                                               if self._owns(peer, k)}
        theirs: dict[str, int] = {}
        for q in self.participants:
            if q != p:
                theirs.update(self.totals[q])
        key = topics.PROVISIONAL.format(participant=p)
        totals = dict(self.out.sent_total)
        totals[topics.CLOCK] = totals.get(topics.CLOCK, 0) + 1   # g's
        chain: list[_Provisional] = []
        t_prev, step, at, size = g.t_ns, g.step, 0, 0
        for t, own in times:
            start = at
            while at < len(msgs) and msgs[at].t_ns <= t:
                at += 1
            step_msgs = [m for m in msgs[start:at] if m.t_ns > t_prev]
            frames: dict[str, list[bytes]] = {}
            for m in step_msgs:
                topic = registry.topic_of(m)
                seq = totals.get(topic, 0)
                totals[topic] = seq + 1
                if topic in inputs:
                    frames.setdefault(topic, []).append(codec.encode(m, seq, t, keep=True))
            published = {**totals, **theirs}
            published[topics.CLOCK] = totals.get(topics.CLOCK, 0) + 1
            if self._addressed_at(t, published, peers) != (p,):
                break
            clock_seq = totals.get(topics.CLOCK, 0)
            totals[topics.CLOCK] = clock_seq + 1
            cond = {"step": step + 1, "after": step, "next_min_ns": t, "next_max_ns": t if own else -1, "quiet": quiet}
            if peer is not None:
                cond["peer"] = {"name": peer, "step": g.step, "after_ns": t, "loud": int(loud), "quiet": peer_quiet}
                if t == g.t_ns:
                    cond["delta"] = 1
            pg = ClockGrantMsg(t_ns=t, step=step + 1, epoch_ns=self.epoch_ns, end_ns=self.end_ns, published=published,
                               participants=[p])
            sections = [(key, _encode_cond(cond))]
            sections += [(topic, frame) for topic, payloads in frames.items() for frame in codec.frames(payloads)]
            sections.append((topics.CLOCK, codec.encode(pg, clock_seq, t)))
            nested = bundle.pack(sections)
            size += len(nested)
            if size > MAX_PROVISIONAL_BYTES:
                break
            chain.append(_Provisional(step + 1, t, (p,), cond, step_msgs, nested))
            t_prev, step = t, step + 1
        return chain

    def finish(self, status: str, reason: str) -> RunEndMsg:
        t_events = self.master.now_ns if self.master.now_ns is not None else self.epoch_ns
        for ev in self.inbox.anomalies.events(t_events, "sim"):
            self.out.publish(ev, t_events)
        published = self._published()
        published[topics.RUN_END] = published.get(topics.RUN_END, 0) + 1
        t = self.master.now_ns if self.master.now_ns is not None else self.epoch_ns
        end = RunEndMsg(t_ns=t, status=status, reason=reason, published=published, steps=self.step_no)
        self.out.publish(end, t)
        self.finished = True
        self.run_end = end
        return end
