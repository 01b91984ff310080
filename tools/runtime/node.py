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

import threading
from collections import deque
from typing import Callable

from interfaces import codec, registry, topics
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
        """Send the held frames (topics in first-published order)."""
        held, self._held = self._held, {}
        if self._publish_many is not None:  # a transport that bundles a step's frames (tools.runtime.zenoh_bus)
            self._publish_many([(topic, frame) for topic, payloads in held.items() for frame in codec.frames(payloads)],
                               defer=self.defer)
            return
        publish = self.bus.publish
        for topic, payloads in held.items():
            for frame in codec.frames(payloads):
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


def _counts_ok(counts) -> bool:
    return type(counts) is dict and all(type(k) is str and type(v) is int and v >= 0 for k, v in counts.items())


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

    def __init__(self, component, bus, waiter: Waiter = immediate_waiter) -> None:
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
        g = got[0]
        with self.inbox.lock:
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
        self.out.publish(req, grant.t_ns)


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


class SimNode:
    """The simulator on a bus: master of simulated time, publisher of the truth."""

    def __init__(self, simulator, bus, participants: list[str], epoch_ns: int, end_ns: int,
                 heartbeat_ns: int, waiter: Waiter = immediate_waiter, consumed_topics: set[str] | None = None,
                 wake_topics: dict[str, frozenset[str] | None] | None = None) -> None:
        """``consumed_topics``: every topic some component takes as input (None: every topic).
        Only new messages on these topics call for a delta cycle. ``wake_topics``: per
        participant, the topics that call for its grant when it wakes only when due
        (``interfaces.component.wake_topics``); a participant it lacks or maps to None is
        named in every grant."""
        self.sim = simulator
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
            if self.request_topics.get(topic) != r.participant:
                why = f"on {topic}, not {r.participant}'s request topic"
            elif r.step != step:
                why = f"for grant {r.step}, the current grant is {step}"
            elif r.participant not in self.addressed:
                why = f"grant {step} does not name {r.participant}"
            elif r.participant in self._pending_requests and self._pending_requests[r.participant].step == step:
                why = "a second answer to the same grant"
            elif not (_counts_ok(r.sent_total) and all(self._owns(r.participant, t) for t in r.sent_total)):
                why = "its counts name topics the participant does not own"
            if why:
                self.inbox.anomalies.add("request_refused", f"time request from {r.participant}: {why} (refused)")
                return
            self._pending_requests[r.participant] = r
            self.inbox.lock.notify_all()

    def _owns(self, participant: str, topic: str) -> bool:
        return topic.startswith(f"epg/{participant}/") or self.request_topics.get(topic) == participant

    def _requests_in(self, step: int) -> bool:
        return all(p in self._pending_requests and self._pending_requests[p].step == step for p in self.addressed)

    def _addressed_at(self, t: int, published: dict[str, int]) -> tuple[str, ...]:
        """Who the grant at ``t`` names: every participant at the first grant and at the first
        grant at the end; else each one granted every step, and each one that wakes only when
        due whose requested time ``t`` is or that has new messages on its wake topics."""
        if self.step_no == 0 or (t >= self.end_ns and not self._end_granted):
            return tuple(self.participants)
        out = []
        for p in self.participants:
            wake = self.wake_topics[p]
            if wake is None:
                out.append(p)
                continue
            r = self.requests.get(p)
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

    def _own_next(self) -> int:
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
            self.delta |= any(n > before.get(t, 0) for t, n in r.sent_total.items()
                              if (self.consumed_topics is None or t in self.consumed_topics))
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
        t = self.master.next_time(list(self.requests.values()), self._own_next(), self.delta)
        for msg in self.sim.update(t):
            self.out.publish(msg, t)
        for ev in self.inbox.anomalies.events(t, "sim"):
            self.out.publish(ev, t)
        clock_topic = topics.CLOCK
        published = self._published()
        published[clock_topic] = published.get(clock_topic, 0) + 1
        to = self._addressed_at(t, published)
        if t >= self.end_ns:
            self._end_granted = True
        for p in to:
            self._counts_at_grant[p] = published
        g = ClockGrantMsg(t_ns=t, step=self.step_no, epoch_ns=self.epoch_ns, end_ns=self.end_ns, published=published,
                          participants=list(to))
        with self.inbox.lock:
            self.step_no += 1  # before the grant goes out: its answers may come back at once
            self.addressed = to
        # Those the grant leaves out need none of this step's frames yet: a bus that can
        # (tools.runtime.zenoh_bus) sends theirs with their next grant, saving a wake-up.
        self.out.defer = [p for p in self.participants if p not in to]
        try:
            self.out.publish(g, t)
        finally:
            self.out.defer = ()
        # Integrate ahead while the participants work on this grant (the same in every
        # transport, so the truth is too): the protocol's optional work-ahead hook.
        if isinstance(self.sim, WorksAhead):
            self.sim.precompute(self.end_ns)
        return g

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
