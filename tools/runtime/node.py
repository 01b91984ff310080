"""Node runtime: wires one component to a bus and to the conservative time protocol.

This is the only place that knows how messages, counts and grants fit together; it is
used unchanged over the in-memory bus (one process) and over zenoh (three processes),
which is why both give the same messages.

Delivery rule (what makes runs deterministic): at grant ``k`` a node delivers exactly the
messages counted in that grant's ``published`` totals (so messages sent by others during
step ``k`` wait for grant ``k + 1``, whatever the transport's timing), sorted by
``(t_ns, topic, seq)``. A node waits until it has *received* every counted message
before delivering: the counts turn "delivers every message stamped up to that time"
into a check, and a missing message into a loud error instead of a silent difference.
"""
from __future__ import annotations

import threading
from collections import deque
from typing import Callable

from interfaces import codec, registry, topics
from interfaces.component import WorksAhead
from interfaces.messages import ClockGrantMsg, RunEndMsg, TimeRequestMsg


class ProtocolError(RuntimeError):
    """The time protocol was broken (a bug or a lost message): the run must stop."""


Waiter = Callable[[Callable[[], bool], Callable[[], str]], None]


def immediate_waiter(predicate: Callable[[], bool], what: Callable[[], str]) -> None:
    """In-memory bus: delivery is synchronous, so anything awaited must already be there."""
    if not predicate():
        raise ProtocolError(f"in-process run: {what()} has not arrived (a node or bus bug)")


class _Counter:
    """Per-topic publish counter and the publish call itself."""

    def __init__(self, bus) -> None:
        self.bus = bus
        self.sent_total: dict[str, int] = {}

    def publish(self, msg, pub_ns: int) -> str:
        topic = registry.topic_of(msg)
        seq = self.sent_total.get(topic, 0)
        self.sent_total[topic] = seq + 1
        self.bus.publish(topic, codec.encode(msg, seq, pub_ns))
        return topic


class _Inbox:
    """Received messages per topic, delivered in count-bounded, sorted batches."""

    def __init__(self) -> None:
        self.lock = threading.Condition()
        #: Set while a node waits for counted inputs: only then does every arrival wake it
        #: (waking the main thread on each of ~1,000 fixes per grant cost GIL time).
        self.watching = False
        self.pending: dict[str, dict[int, object]] = {}
        self.received: dict[str, int] = {}
        self.delivered: dict[str, int] = {}

    def put(self, topic: str, payload: bytes) -> None:
        msg, seq, _ = codec.decode(topic, payload)
        with self.lock:
            box = self.pending.setdefault(topic, {})
            if seq in box or seq < self.delivered.get(topic, 0):
                raise ProtocolError(f"duplicate message {topic} seq {seq}")
            box[seq] = msg
            self.received[topic] = self.received.get(topic, 0) + 1
            if self.watching:
                self.lock.notify_all()

    def complete(self, counts: dict[str, int], topics_: set[str]) -> bool:
        return all(self.received.get(t, 0) >= counts.get(t, 0) for t in topics_)

    def missing(self, counts: dict[str, int], topics_: set[str]) -> str:
        gaps = [f"{t}: {self.received.get(t, 0)}/{counts[t]}" for t in sorted(topics_)
                if self.received.get(t, 0) < counts.get(t, 0)]
        return ", ".join(gaps)

    def take(self, counts: dict[str, int]) -> list:
        batch = []
        with self.lock:
            for topic, box in self.pending.items():
                start = self.delivered.get(topic, 0)
                stop = counts.get(topic, 0)
                for seq in range(start, stop):
                    batch.append((box[seq].t_ns, topic, seq, box.pop(seq)))
                if stop > start:
                    self.delivered[topic] = stop
        batch.sort(key=lambda e: (e[0], e[1], e[2]))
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
        self.input_topics = {t for cls in component.inputs for t in registry.topics_of(cls)}
        self._allowed_outputs = set(component.outputs) | {TimeRequestMsg}
        for t in sorted(self.input_topics):
            bus.subscribe(t, self.inbox.put)
        bus.subscribe(topics.CLOCK, self._on_clock)
        bus.subscribe(topics.RUN_END, self._on_run_end)
        self._reset = False
        self._last_update_ns: int | None = None
        self._next_wakeup: int | None = None

    def _on_clock(self, topic: str, payload: bytes) -> None:
        msg, _, _ = codec.decode(topic, payload)
        with self.inbox.lock:
            self.grants.append(msg)
            self.inbox.lock.notify_all()

    def _on_run_end(self, topic: str, payload: bytes) -> None:
        msg, _, _ = codec.decode(topic, payload)
        with self.inbox.lock:
            self.run_end = msg
            self.inbox.lock.notify_all()

    def handle_grant(self, grant: ClockGrantMsg) -> None:
        if not self._reset:
            self.component.reset(grant.epoch_ns)
            self._reset = True
        counts = grant.published
        self.wait(lambda: self.inbox.complete(counts, self.input_topics),
                  lambda: f"{self.name}: inputs of grant {grant.step} ({self.inbox.missing(counts, self.input_topics)})")
        batch = self.inbox.take(counts)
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
        nxt = self._next_wakeup
        topic = registry.topic_of(TimeRequestMsg(0, self.name, 0, 0, 0, {}))
        total = dict(self.out.sent_total)
        total[topic] = total.get(topic, 0) + 1
        req = TimeRequestMsg(t_ns=grant.t_ns, participant=self.name, step=grant.step,
                             next_t_ns=-1 if nxt is None else int(nxt), sent=len(outputs), sent_total=total)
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
                 heartbeat_ns: int, waiter: Waiter = immediate_waiter, consumed_topics: set[str] | None = None) -> None:
        """``consumed_topics``: every topic some component takes as input (None: every topic).
        Only new messages on these topics call for a delta cycle."""
        self.sim = simulator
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
        self.input_topics = {t for cls in simulator.inputs for t in registry.topics_of(cls)}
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
        msg, _, _ = codec.decode(topic, payload)
        with self.inbox.lock:
            self._pending_requests[msg.participant] = msg
            self.inbox.lock.notify_all()

    def _requests_in(self, step: int) -> bool:
        return all(p in self._pending_requests and self._pending_requests[p].step == step for p in self.participants)

    def _published(self) -> dict[str, int]:
        total = dict(self.out.sent_total)
        for p in self.participants:
            total.update(self.totals[p])
        return total

    def _own_next(self) -> int:
        now = self.master.now_ns if self.master.now_ns is not None else self.epoch_ns
        beat = self.epoch_ns + ((now - self.epoch_ns) // self.heartbeat_ns + 1) * self.heartbeat_ns
        ev = self.sim.next_wakeup_ns()
        return beat if ev is None else min(beat, ev)

    def collect(self) -> None:
        """Wait for every participant's answer to the last grant and its messages."""
        step = self.step_no - 1
        self.wait(lambda: self._requests_in(step),
                  lambda: f"time requests for grant {step} from {', '.join(self.participants)}")
        with self.inbox.lock:
            self.requests = {p: self._pending_requests[p] for p in self.participants}
        self.delta = False
        for p, r in self.requests.items():
            before = self.totals[p]
            self.delta |= any(n > before.get(t, 0) for t, n in r.sent_total.items()
                              if (self.consumed_topics is None or t in self.consumed_topics))
            self.totals[p] = dict(r.sent_total)
        counts = self._published()
        self.wait(lambda: self.inbox.complete(counts, self.input_topics),
                  lambda: f"sim inputs after grant {step} ({self.inbox.missing(counts, self.input_topics)})")
        for msg in self.inbox.take(counts):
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
        clock_topic = topics.CLOCK
        published = self._published()
        published[clock_topic] = published.get(clock_topic, 0) + 1
        g = ClockGrantMsg(t_ns=t, step=self.step_no, epoch_ns=self.epoch_ns, end_ns=self.end_ns, published=published)
        self.out.publish(g, t)
        self.step_no += 1
        # Integrate ahead while the participants work on this grant (the same in every
        # transport, so the truth is too): the protocol's optional work-ahead hook.
        if isinstance(self.sim, WorksAhead):
            self.sim.precompute(self.end_ns)
        return g

    def finish(self, status: str, reason: str) -> RunEndMsg:
        published = self._published()
        published[topics.RUN_END] = published.get(topics.RUN_END, 0) + 1
        t = self.master.now_ns if self.master.now_ns is not None else self.epoch_ns
        end = RunEndMsg(t_ns=t, status=status, reason=reason, published=published, steps=self.step_no)
        self.out.publish(end, t)
        self.finished = True
        self.run_end = end
        return end
