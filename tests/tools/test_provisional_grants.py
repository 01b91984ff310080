"""Provisional grants (``tools.runtime.node.SimNode``) change round trips, never messages.

The real components of a short mission with firings run over a queued bundling bus in one
process (what zenoh does for the run's processes: one bundle per receiver and step, sections
in order, ``skip`` and ``direct`` honoured, each receiver's node run after each bundle); every
message published must be the one the plain in-process run publishes, bit for bit and in
the same order per topic, while most of the flight's poll grants go out provisionally.
The flight is sent the ground's answers (``composition.followed_answers``), so chains also
start at the grants that name the ground, a contact's uplink delta cycle included. The
conditions both ends apply (:func:`provisional_holds`, :func:`provisional_peer_holds`) and
the participant's refusals of malformed provisional grants and answers are checked on their own.
"""
from collections import deque
from types import SimpleNamespace

import pytest

from interfaces import bundle, codec, scenario, topics
from interfaces.bus import InMemoryBus, key_matches
from interfaces.messages import TimeRequestMsg
from tools.runtime import composition
from tools.runtime import node as node_mod
from tools.runtime.node import ParticipantNode, SimNode, provisional_holds, provisional_peer_holds

ROOT = scenario.default_path().parent
DAYS = 1.5


class _Hub:
    """Bundles queued per receiver, delivered in order; after each, the receiver's node runs."""

    def __init__(self) -> None:
        self.queue: deque = deque()
        self.buses: dict[str, "_HubBus"] = {}
        self.published: list[tuple[str, bytes]] = []   # every frame but the direct sections, in order
        self.bundles = 0
        self.chain_bytes: list[int] = []   # the size of each chain sent (its direct sections)

    def run(self) -> None:
        while self.queue:
            dst, sections = self.queue.popleft()
            bus = self.buses[dst]
            for topic, frame in sections:
                for key, cb in bus.subs:
                    if key_matches(key, topic):
                        cb(topic, frame)
            bus.after()


class _HubBus:
    direct_sections = True

    def __init__(self, hub: _Hub, name: str) -> None:
        self.hub, self.name, self.subs = hub, name, []
        self.after = lambda: None
        hub.buses[name] = self

    def subscribe(self, key_expr, callback) -> None:
        self.subs.append((key_expr, callback))

    def publish(self, topic, payload) -> None:
        self.publish_many([(topic, payload)])

    def publish_many(self, items, defer=(), skip=(), direct=None) -> None:
        self.hub.published += items
        for dst, bus in self.hub.buses.items():
            if dst == self.name:
                continue
            sections = [(t, f) for t, f in items if dst not in skip and any(key_matches(k, t) for k, _ in bus.subs)]
            mine = (direct or {}).get(dst, [])
            if mine:
                self.hub.chain_bytes.append(sum(len(f) for _, f in mine))
            sections += mine
            if sections:
                self.hub.queue.append((dst, sections))
                self.hub.bundles += 1


def _scenario():
    return scenario.load(ROOT / "short_setup.yaml").with_overrides(days=DAYS)


def _nodes(sc, bus_for, periods, follows=None):
    follows = composition.followed_answers() if follows is None else follows
    parts = [ParticipantNode(composition.build_participant(n, sc), bus_for(n), follows=follows.get(n, ()))
             for n in composition.PARTICIPANTS]
    truth = composition.build_sim(sc)
    truth.work_ahead_ns = 4 * 3600 * 10**9   # as on the zenoh simulator's worker: chains need the truth ahead
    sim = SimNode(truth, bus_for("sim"), list(composition.PARTICIPANTS), sc.epoch_ns, sc.end_ns,
                  composition.HEARTBEAT_NS, consumed_topics=composition.consumed_topics(),
                  wake_topics=composition.wake_topics(), provisional_periods=periods, inputs_of=composition.inputs_of(),
                  follows=follows)
    return sim, parts


def _per_topic(published):
    out: dict[str, list[bytes]] = {}
    for topic, frame in published:
        out.setdefault(topic, []).extend(codec.split_frame(frame))
    return out


@pytest.fixture(scope="module")
def runs():
    sc = _scenario()
    plain = InMemoryBus()
    seen: list[tuple[str, bytes]] = []
    plain.subscribe(topics.ROOT, lambda t, f: seen.append((t, f)))
    sim, parts = _nodes(sc, lambda n: plain, composition.provisional_periods(sc))
    while sim.grant() is not None:
        for p in parts:
            while p.grants:
                p.handle_grant(p.grants.popleft())
    assert sim.provisional_sent == 0   # the in-memory bus has no direct sections

    hub, sim2, parts2 = _hub_run(sc)
    return _per_topic(seen), _per_topic(hub.published), sim, sim2, parts2


def _hub_run(sc, follows=None):
    """The scenario over the bundling hub, provisional grants on (``follows``: who is sent
    whose answers; default the run's)."""
    hub = _Hub()
    sim2, parts2 = _nodes(sc, lambda n: _HubBus(hub, n), composition.provisional_periods(sc), follows)
    sim2.committed = []   # the provisional grants committed, in order
    answered = sim2._provisional_answered

    def recorded():
        head = answered()
        if head is not None:
            sim2.committed.append(head)
        return head
    sim2._provisional_answered = recorded
    hub.buses["sim"].after = sim2.run_ready
    for p in parts2:
        hub.buses[p.name].after = p.run_ready
    sim2.run_ready()
    hub.run()
    assert sim2.finished and all(p.run_end is not None and p.run_end.status == "completed" for p in parts2)
    return hub, sim2, parts2


def test_every_message_is_the_plain_runs_bit_for_bit(runs):
    plain, provisional, sim, sim2, _ = runs
    assert set(plain) == set(provisional)
    for topic in plain:
        assert provisional[topic] == plain[topic], topic
    assert sim2.step_no == sim.step_no > 100


def test_most_poll_grants_go_out_provisionally_and_some_are_dropped(runs):
    _, provisional, _, sim2, parts2 = runs
    flight = next(p for p in parts2 if p.name == "flight")
    # the flight acted on each provisional grant the simulator committed, on no other
    assert flight.provisional_taken == sim2.provisional_committed > sim2.step_no // 4
    # firings, uplinks and contacts break chains: some were sent and dropped
    assert sim2.provisional_sent > sim2.provisional_committed
    assert not any(t.startswith("epg/sim/provisional") for t in provisional)   # never on the log's topics


def test_a_chain_keeps_to_its_byte_bound_and_the_messages_stay_the_plain_runs(runs, monkeypatch):
    """The bound is only a bound: a tight one cuts chains shorter (more round trips), and
    changes no message."""
    plain, _, _, sim2, _ = runs
    bound = 20_000   # about one flight step of this scenario
    monkeypatch.setattr(node_mod, "MAX_PROVISIONAL_BYTES", bound)
    hub, tight, _ = _hub_run(_scenario())
    assert hub.chain_bytes and max(hub.chain_bytes) <= bound
    assert tight.provisional_committed < sim2.provisional_committed
    provisional = _per_topic(hub.published)
    assert set(provisional) == set(plain) and all(provisional[t] == plain[t] for t in plain)


def test_chains_start_at_the_grounds_grants_too_and_change_no_message(runs):
    """With the ground's answers sent to the flight, a grant that names both starts a chain
    (a contact's uplink delta cycle first, when guessed): fewer round trips, the same messages
    as without (and as the plain run)."""
    plain, _, _, sim2, _ = runs
    peer = [c for c in sim2.committed if "peer" in c.cond]
    assert peer and any(c.cond.get("delta") for c in peer) and any(not c.cond.get("delta") for c in peer)
    assert all(c.cond["peer"]["name"] == "ground" for c in peer)
    hub, alone, _ = _hub_run(_scenario(), follows={})
    assert not any("peer" in c.cond for c in alone.committed)
    assert sim2.provisional_committed > alone.provisional_committed   # fewer round trips
    provisional = _per_topic(hub.published)
    assert set(provisional) == set(plain) and all(provisional[t] == plain[t] for t in plain)


def _answer(step, nxt, sent_total, participant="flight"):
    return TimeRequestMsg(t_ns=0, participant=participant, step=step, next_t_ns=nxt, sent=0, sent_total=sent_total)


def test_the_peers_condition_holds_only_for_the_assumed_answer():
    up = "epg/ground/uplink"
    quiet = {"name": "ground", "step": 7, "after_ns": 500, "loud": 0, "quiet": {up: 3}}
    assert provisional_peer_holds(quiet, _answer(7, 501, {up: 3}, "ground"))
    assert provisional_peer_holds(quiet, _answer(7, -1, {up: 3}, "ground"))         # no time asked
    assert not provisional_peer_holds(quiet, _answer(7, 500, {up: 3}, "ground"))    # due at the step: named
    assert not provisional_peer_holds(quiet, _answer(7, 400, {up: 3}, "ground"))    # due before it
    assert not provisional_peer_holds(quiet, _answer(7, 900, {up: 4}, "ground"))    # an uplink: delta cycle
    assert not provisional_peer_holds(quiet, _answer(6, 900, {up: 3}, "ground"))    # another grant's answer
    assert not provisional_peer_holds(quiet, _answer(7, 900, {up: 3}, "flight"))    # another's answer
    loud = dict(quiet, loud=1)   # the delta cycle after an uplink was assumed
    assert provisional_peer_holds(loud, _answer(7, 900, {up: 4}, "ground"))
    assert not provisional_peer_holds(loud, _answer(7, 900, {up: 3}, "ground"))


def test_a_forged_answer_of_a_followed_participant_is_refused_with_an_event():
    node = ParticipantNode(SimpleNamespace(name="flight", inputs=(), outputs=()), InMemoryBus(), follows=("ground",))
    topic = topics.TIME_REQUEST["ground"]
    node._on_peer_answer(topic, codec.encode(_answer(3, 9, {}, "flight"), 0, 0))   # flight's, on ground's topic
    node._on_peer_answer(topic, b"{not json")
    assert not node._peer_answers
    assert [e.event_id for e in node.inbox.anomalies.events(0, "flight")] == ["input_bad_answer", "input_undecodable"]
    node._on_peer_answer(topic, codec.encode(_answer(3, 9, {}, "ground"), 0, 0))
    assert node._peer_answers["ground"].step == 3


def test_the_condition_holds_only_for_the_assumed_answer():
    own = {"step": 8, "after": 7, "next_min_ns": 500, "next_max_ns": 500, "quiet": {"epg/flight/thrust": 2}}
    assert provisional_holds(own, _answer(7, 500, {"epg/flight/thrust": 2}))
    assert not provisional_holds(own, _answer(7, 600, {"epg/flight/thrust": 2}))      # another time
    assert not provisional_holds(own, _answer(7, -1, {"epg/flight/thrust": 2}))       # no time
    assert not provisional_holds(own, _answer(7, 500, {"epg/flight/thrust": 3}))      # a command: delta cycle
    assert not provisional_holds(own, _answer(6, 500, {"epg/flight/thrust": 2}))      # another grant's answer
    other = dict(own, next_max_ns=-1)   # somebody else is due at 500: any later time, or none, will do
    assert provisional_holds(other, _answer(7, 900, {"epg/flight/thrust": 2}))
    assert provisional_holds(other, _answer(7, -1, {"epg/flight/thrust": 2}))
    assert not provisional_holds(other, _answer(7, 400, {"epg/flight/thrust": 2}))
    assert not provisional_holds(other, _answer(7, 900, {}))  # (a count gone is a change too)


@pytest.mark.parametrize("payload, why", [
    (b"not a bundle", "no header line"),
    (bundle.pack([("epg/sim/clock", b"{}")]), "not a condition, frames and a grant"),
    (bundle.pack([("epg/sim/provisional/flight", b"[1]"), ("epg/sim/clock", b"{}")]), "Expected `object`"),
    (bundle.pack([("epg/sim/provisional/flight", b'{"step": 1}'), ("epg/sim/clock", b"{}")]), "malformed condition"),
    (bundle.pack([("epg/sim/provisional/flight", b'{"step": "x"'), ("epg/sim/clock", b"{}")]), "refused"),
    (bundle.pack([("epg/sim/provisional/flight", b'{"step": 2, "after": 1, "next_min_ns": 5, "next_max_ns": 5, '
                   b'"quiet": {}, "peer": {"name": "ground", "step": "1"}}'), ("epg/sim/clock", b"{}")]),
     "malformed condition"),
])
def test_a_malformed_provisional_grant_is_refused_with_an_event_never_raised(payload, why):
    node = ParticipantNode(SimpleNamespace(name="flight", inputs=(), outputs=()), InMemoryBus())
    node._on_provisional("epg/sim/provisional/flight", payload)
    assert not node._provisional
    events = node.inbox.anomalies.events(0, "flight")
    assert [e.event_id for e in events] == ["input_bad_provisional"] and why in events[0].text
