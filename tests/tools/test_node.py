"""Time protocol: the master's grant rule and the nodes' deterministic delivery."""
import pytest

from interfaces import codec, registry
from interfaces.bus import InMemoryBus
from interfaces.messages import ClockGrantMsg, GnssFixMsg, TimeRequestMsg
from tools.runtime.node import ParticipantNode, ProtocolError, TimeMaster

E = 1717200000000000000


def req(p, nxt, sent=0, t=E):
    return TimeRequestMsg(t, p, 0, nxt, sent, {})


def test_first_grant_is_the_epoch_then_the_earliest_request():
    m = TimeMaster(E, E + 100)
    assert m.next_time([], None) == E
    assert m.next_time([req("flight", E + 30), req("ground", E + 20)], E + 50) == E + 20
    assert m.next_time([req("flight", E + 30), req("ground", -1)], E + 50) == E + 30
    assert m.next_time([req("flight", -1), req("ground", -1)], None) == E + 100  # nobody needs a grant: the end


def test_a_participant_that_sent_something_another_consumes_gets_a_delta_cycle_at_the_same_time():
    m = TimeMaster(E, E + 100)
    m.next_time([], None)
    assert m.next_time([req("flight", E + 30, sent=1), req("ground", E + 50)], None, delta=True) == E
    assert m.next_time([req("flight", E + 30, sent=1), req("ground", E + 50)], None, delta=False) == E + 30


def test_endless_delta_cycles_and_requests_in_the_past_stop_the_run():
    m = TimeMaster(E, E + 100)
    m.next_time([], None)
    m.next_time([req("flight", E + 40)], None)
    with pytest.raises(ProtocolError, match="before the current grant"):
        m.next_time([req("flight", E + 10)], None)
    m2 = TimeMaster(E, E + 100)
    m2.next_time([], None)
    with pytest.raises(ProtocolError, match="delta cycles"):
        for _ in range(TimeMaster.MAX_DELTA_CYCLES + 2):
            m2.next_time([req("flight", E + 40, sent=1)], None, delta=True)


class Echo:
    name = "flight"
    inputs = (GnssFixMsg,)
    outputs = ()

    def __init__(self):
        self.seen = []

    def reset(self, t):
        pass

    def on_message(self, m):
        self.seen.append((m.t_ns, m.spacecraft))

    def update(self, t):
        return []

    def next_wakeup_ns(self):
        return None


def _fix(t, sc):
    return GnssFixMsg(t, sc, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0), 5.0, 0.05)


def test_delivery_is_sorted_and_bounded_by_the_grant_counts_whatever_the_arrival_order():
    fixes = [_fix(E + 2, "target"), _fix(E + 1, "chaser"), _fix(E + 1, "target"), _fix(E + 3, "chaser")]
    orders = [[0, 1, 2, 3], [3, 2, 1, 0], [1, 3, 0, 2]]
    results = []
    for order in orders:
        bus = InMemoryBus()
        comp = Echo()
        node = ParticipantNode(comp, bus)
        seqs = {}
        encoded = []
        for f in fixes:
            topic = registry.topic_of(f)
            encoded.append((topic, codec.encode(f, seqs.setdefault(topic, 0), E)))
            seqs[topic] += 1
        # Only the first fix of each topic is counted in this grant; the rest waits for the next.
        for k in order:
            bus.publish(*encoded[k])
        counts = {"epg/sim/gnss/target": 1, "epg/sim/gnss/chaser": 1}
        node.handle_grant(ClockGrantMsg(E + 5, 0, E, E + 10, counts, ["flight", "ground"]))
        first = list(comp.seen)
        node.handle_grant(ClockGrantMsg(E + 5, 1, E, E + 10, {"epg/sim/gnss/target": 2, "epg/sim/gnss/chaser": 2}, ["flight", "ground"]))
        results.append((first, list(comp.seen)))
    assert all(r == results[0] for r in results)
    first, everything = results[0]
    assert first == [(E + 1, "chaser"), (E + 2, "target")]  # seq 0 of each topic, sorted by time
    assert everything[2:] == [(E + 1, "target"), (E + 3, "chaser")]


def test_a_counted_message_that_never_arrived_is_an_error():
    node = ParticipantNode(Echo(), InMemoryBus())
    with pytest.raises(ProtocolError, match="gnss/chaser: 0/1"):
        node.handle_grant(ClockGrantMsg(E, 0, E, E + 10, {"epg/sim/gnss/chaser": 1}, ["flight", "ground"]))


class Chatty(Echo):
    """Emits an event on every update: must not be re-run in a delta cycle with no new input."""

    outputs = (__import__("interfaces.messages", fromlist=["EventMsg"]).EventMsg,)

    def __init__(self):
        super().__init__()
        self.updates = 0

    def update(self, t):
        from interfaces.messages import EventMsg

        self.updates += 1
        return [EventMsg(t, "flight", "info", "tick", "tick")]


def test_a_delta_cycle_without_new_input_does_not_run_the_component_again():
    comp = Chatty()
    node = ParticipantNode(comp, InMemoryBus())
    node.handle_grant(ClockGrantMsg(E, 0, E, E + 10, {}, ["flight", "ground"]))
    node.handle_grant(ClockGrantMsg(E, 1, E, E + 10, {}, ["flight", "ground"]))  # same time, nothing new
    assert comp.updates == 1
    node.handle_grant(ClockGrantMsg(E + 5, 2, E, E + 10, {}, ["flight", "ground"]))
    assert comp.updates == 2


def test_only_messages_another_component_consumes_call_for_a_delta_cycle():
    from interfaces.messages import FlightTelemetryMsg, UplinkFrameMsg
    from tools.runtime import composition

    consumed = composition.consumed_topics()
    assert registry.topics_of(UplinkFrameMsg)[0] in consumed  # the flight reacts to uplinks at once
    assert registry.topics_of(FlightTelemetryMsg)[0] not in consumed  # only the log reads telemetry
    assert "epg/flight/thrust" in consumed and "epg/sim/gnss/chaser" in consumed


# ----------------------------------------------------------------- defence in depth
def _events(bus_log, source="flight"):
    out = []
    for topic, frame in bus_log:
        if topic == f"epg/{source}/event":
            out += [codec.decode(topic, payload)[0].event_id for payload in codec.split_frame(frame)]
    return out


def _logged_bus():
    bus = InMemoryBus()
    seen = []
    bus.subscribe("epg/**", lambda t, p: seen.append((t, p)))
    return bus, seen


def _grant(node, bus, step, t, counts):
    bus.publish("epg/sim/clock", codec.encode(ClockGrantMsg(t, step, E, E + 100, counts, ["flight", "ground"]), step, t))
    node.handle_grant(node.grants.popleft())


def test_undecodable_unknown_and_duplicate_inputs_are_refused_with_events_never_raised():
    bus, seen = _logged_bus()
    comp = Echo()
    node = ParticipantNode(comp, bus)
    fix = codec.encode(_fix(E, "chaser"), 0, E)
    for junk in (b"\x00\xffjunk", b"[1, 2]", b'{"seq": 0}', b'{"seq":"a","pub_ns":0,"t_ns":0}'):
        node.inbox.put("epg/sim/gnss/chaser", junk)
    node.inbox.put("epg/evil/topic", fix)
    node.inbox.put("epg/sim/gnss/chaser", fix)
    node.inbox.put("epg/sim/gnss/chaser", fix)  # the same seq again
    _grant(node, bus, 0, E, {"epg/sim/gnss/chaser": 1})
    assert comp.seen == [(E, "chaser")]
    counts = node.inbox.anomalies.counts
    assert counts == {"input_undecodable": 4, "input_unknown_topic": 1, "input_duplicate": 1}
    assert sorted(_events(seen)) == sorted(["input_undecodable"] * 4 + ["input_unknown_topic", "input_duplicate"])


def test_a_seq_far_ahead_is_refused_and_cannot_stand_in_for_a_missing_one():
    bus, seen = _logged_bus()
    comp = Echo()
    node = ParticipantNode(comp, bus)
    node.inbox.put("epg/sim/gnss/chaser", codec.encode(_fix(E, "chaser"), 10**6, E))
    node.inbox.put("epg/sim/gnss/chaser", codec.encode(_fix(E, "chaser"), 3, E))  # ahead, kept for later
    with pytest.raises(ProtocolError, match="gnss/chaser: 0/1"):
        node.handle_grant(ClockGrantMsg(E, 0, E, E + 100, {"epg/sim/gnss/chaser": 1}, ["flight", "ground"]))
    for seq in range(3):
        node.inbox.put("epg/sim/gnss/chaser", codec.encode(_fix(E + seq, "chaser"), seq, E))
    node.handle_grant(ClockGrantMsg(E + 10, 0, E, E + 100, {"epg/sim/gnss/chaser": 4}, ["flight", "ground"]))
    assert [t for t, _ in comp.seen] == [E, E, E + 1, E + 2]
    assert node.inbox.anomalies.counts == {"input_seq_far_ahead": 1}


def test_grants_out_of_sequence_and_messages_from_after_the_grant_are_refused():
    bus, seen = _logged_bus()
    comp = Echo()
    node = ParticipantNode(comp, bus)
    forged = [ClockGrantMsg(E + 100, 0, E, E + 100, {}, ["flight", "ground"]),  # first grant not at the epoch ("end time before the run")
              ClockGrantMsg(E, 7, E, E + 100, {}, ["flight", "ground"]),  # a step that was not granted
              ClockGrantMsg(E, 0, E, E + 100, {"epg/sim/gnss/chaser": "x"}, ["flight", "ground"])]
    for g in forged:
        node._on_clock("epg/sim/clock", codec.encode(g, 0, E))
    assert not node.grants
    node.inbox.put("epg/sim/gnss/chaser", codec.encode(_fix(E + 50, "chaser"), 0, E))  # stamped after the grant
    _grant(node, bus, 0, E, {"epg/sim/gnss/chaser": 1})
    node._on_clock("epg/sim/clock", codec.encode(ClockGrantMsg(E, 0, E, E + 100, {}, ["flight", "ground"]), 1, E))  # step 0 again
    assert comp.seen == [] and not node.grants
    _grant(node, bus, 1, E + 10, {"epg/sim/gnss/chaser": 1})
    assert node.inbox.anomalies.counts == {"grant_refused": 4, "input_from_the_future": 1}
    assert _events(seen).count("grant_refused") == 4


def test_a_run_end_that_does_not_close_the_grants_received_is_refused():
    from interfaces.messages import RunEndMsg

    bus, _ = _logged_bus()
    node = ParticipantNode(Echo(), bus)
    _grant(node, bus, 0, E, {})
    node._on_run_end("epg/sim/run_end", codec.encode(RunEndMsg(E, "completed", "forged", {}, 0), 0, E))
    assert node.run_end is None and node.inbox.anomalies.counts == {"run_end_refused": 1}
    # One counting grants not received yet waits for them (on plain keys a run end can overtake
    # the last grants), and is judged when they are in.
    node._on_run_end("epg/sim/run_end", codec.encode(RunEndMsg(E, "completed", "early", {}, 3), 0, E))
    assert node.run_end is None and node.inbox.anomalies.counts == {"run_end_refused": 1}
    node._on_run_end("epg/sim/run_end", codec.encode(RunEndMsg(E, "completed", "end", {}, 1), 0, E))
    assert node.run_end is not None and node.run_end.reason == "end"
    _grant(node, bus, 1, E, {})
    _grant(node, bus, 2, E, {})  # the early one's count reached: refused, the run has ended
    assert node.run_end.reason == "end" and node.inbox.anomalies.counts == {"run_end_refused": 2}


def test_a_run_end_that_overtook_the_last_grants_is_taken_when_they_are_in():
    from interfaces.messages import RunEndMsg

    bus, _ = _logged_bus()
    node = ParticipantNode(Echo(), bus)
    _grant(node, bus, 0, E, {})
    node._on_run_end("epg/sim/run_end", codec.encode(RunEndMsg(E, "completed", "end", {}, 2), 0, E))
    assert node.run_end is None
    _grant(node, bus, 1, E, {})
    assert node.run_end is not None and node.run_end.reason == "end" and node.inbox.anomalies.counts == {}


class Quiet:
    name = "sim"
    inputs = (__import__("interfaces.messages", fromlist=["ThrustCommandMsg"]).ThrustCommandMsg,)
    outputs = ()

    def reset(self, t):
        pass

    def on_message(self, m):
        pass

    def update(self, t):
        return []

    def precompute(self, t):
        pass

    def next_wakeup_ns(self):
        return None


def test_the_simulator_refuses_requests_for_other_grants_topics_or_owners():
    from tools.runtime.node import SimNode

    bus, seen = _logged_bus()
    sim = SimNode(Quiet(), bus, ["flight", "ground"], E, E + 100, 50)
    sim.grant()
    bad = [("epg/time/request/flight", TimeRequestMsg(E, "flight", 3, -1, 0, {})),  # a grant not issued
           ("epg/time/request/flight", TimeRequestMsg(E, "ground", 0, -1, 0, {})),  # ground's on flight's topic
           ("epg/time/request/ground", TimeRequestMsg(E, "ground", 0, -1, 0, {"epg/sim/clock": 9}))]  # not its own
    for topic, r in bad:
        bus.publish(topic, codec.encode(r, 0, E))
    assert sim._pending_requests == {}
    good = {"flight": {"epg/time/request/flight": 1}, "ground": {"epg/time/request/ground": 1}}
    for p, tot in good.items():
        bus.publish(f"epg/time/request/{p}", codec.encode(TimeRequestMsg(E, p, 0, -1, 0, tot), 0, E))
    bus.publish("epg/time/request/flight",
                codec.encode(TimeRequestMsg(E, "flight", 0, -1, 0, good["flight"]), 1, E))  # a second answer
    g = sim.grant()
    assert g.step == 1
    assert sim.inbox.anomalies.counts == {"request_refused": 4}
    assert _events(seen, "sim").count("request_refused") == 4


# ---------------------------------------------------------------------------- frames
def _frame(*payloads):
    return codec.join_frame(list(payloads))


def test_a_frame_delivers_each_of_its_messages_as_if_published_alone():
    """One publication of three fixes = three publications of one (same delivery, same counts)."""
    fixes = [codec.encode(_fix(E - 9 + k, "chaser"), k, E) for k in range(3)]
    got = []
    for framing in ([_frame(*fixes)], [_frame(*fixes[:2]), fixes[2]], fixes):
        bus = InMemoryBus()
        comp = Echo()
        node = ParticipantNode(comp, bus)
        for f in framing:
            node.inbox.put("epg/sim/gnss/chaser", f)
        _grant(node, bus, 0, E, {"epg/sim/gnss/chaser": 3})
        assert node.inbox.anomalies.counts == {}
        got.append(comp.seen)
    assert got[0] == got[1] == got[2] == [(E - 9, "chaser"), (E - 8, "chaser"), (E - 7, "chaser")]


def test_a_bad_line_of_a_frame_is_refused_alone_and_the_good_ones_are_kept():
    bus, seen = _logged_bus()
    comp = Echo()
    node = ParticipantNode(comp, bus)
    good = [codec.encode(_fix(E - 9 + k, "chaser"), k, E) for k in range(2)]
    for bad in (b"\x00\xffjunk", b"", b'{"seq":5}', b'{"seq":-1,"pub_ns":0,"t_ns":0}'):
        node.inbox.put("epg/sim/gnss/chaser", _frame(good[0], bad, good[1]))
    _grant(node, bus, 0, E, {"epg/sim/gnss/chaser": 2})
    assert comp.seen == [(E - 9, "chaser"), (E - 8, "chaser")]
    # the first frame brought both good fixes; the next three repeat them: duplicates
    assert node.inbox.anomalies.counts == {"input_undecodable": 4, "input_duplicate": 6}
    assert sorted(_events(seen)) == sorted(["input_undecodable"] * 4 + ["input_duplicate"] * 6)


def test_forged_frames_mixing_seqs_or_oversized_are_refused_whole_loudly_and_never_raise(monkeypatch):
    bus, seen = _logged_bus()
    comp = Echo()
    node = ParticipantNode(comp, bus)
    fx = [codec.encode(_fix(E - 9 + k, "chaser"), k, E) for k in range(4)]
    node.inbox.put("epg/sim/gnss/chaser", _frame(fx[1], fx[0]))            # seqs going back
    node.inbox.put("epg/sim/gnss/chaser", _frame(fx[0], fx[0]))            # a seq twice
    node.inbox.put("epg/sim/gnss/chaser", _frame(fx[2], fx[3], fx[2]))     # mixed
    monkeypatch.setattr(codec, "MAX_FRAME_BYTES", 3 * len(fx[0]))
    node.inbox.put("epg/sim/gnss/chaser", _frame(*fx))                     # too large
    node.inbox.put("epg/sim/gnss/chaser", fx[0] + b" " * (3 * len(fx[0])))  # one message, too large
    monkeypatch.setattr(codec, "MAX_FRAME_BYTES", 8 << 20)
    monkeypatch.setattr(codec, "MAX_FRAME_MESSAGES", 3)
    node.inbox.put("epg/sim/gnss/chaser", _frame(*fx))                     # too many lines
    node.inbox.put("epg/sim/gnss/chaser", b"\n" * 10)                      # nothing but newlines
    assert node.inbox.anomalies.counts == {"input_bad_frame": 7}
    assert node.inbox.contiguous == {} and node.inbox.pending == {}        # nothing of them kept
    monkeypatch.setattr(codec, "MAX_FRAME_MESSAGES", 10_000)
    node.inbox.put("epg/sim/gnss/chaser", _frame(*fx))                     # the genuine frame
    _grant(node, bus, 0, E, {"epg/sim/gnss/chaser": 4})
    assert comp.seen == [(E - 9 + k, "chaser") for k in range(4)]
    assert _events(seen).count("input_bad_frame") == 7


def test_a_frame_on_a_control_topic_is_refused_the_grants_are_single_messages():
    bus, seen = _logged_bus()
    node = ParticipantNode(Echo(), bus)
    g = [codec.encode(ClockGrantMsg(E, k, E, E + 100, {}, ["flight", "ground"]), k, E) for k in range(2)]
    bus.publish("epg/sim/clock", _frame(*g))
    assert not node.grants and node.inbox.anomalies.counts == {"input_undecodable": 1}


def test_a_node_sends_one_frame_per_topic_and_step_then_the_message_that_ends_the_step():
    class Chatty(Echo):
        outputs = (GnssFixMsg,)

        def update(self, t):
            return [_fix(t, "chaser"), _fix(t, "target"), _fix(t, "chaser")]

    bus, seen = _logged_bus()
    node = ParticipantNode(Chatty(), bus)
    _grant(node, bus, 0, E, {})
    mine = [(t, codec.split_frame(f)) for t, f in seen if t != "epg/sim/clock"]
    assert [t for t, _ in mine] == ["epg/sim/gnss/chaser", "epg/sim/gnss/target", "epg/time/request/flight"]
    assert [[codec.decode(t, p)[1] for p in ps] for t, ps in mine] == [[0, 1], [0], [0]]
    req = codec.decode("epg/time/request/flight", mine[2][1][0])[0]
    assert req.sent_total == {"epg/sim/gnss/chaser": 2, "epg/sim/gnss/target": 1, "epg/time/request/flight": 1}


# ---------------------------------------------------------------------------- grants that name participants
class Waker(Echo):
    """A participant granted only when due: at its own times and when a chaser fix arrives."""
    name = "ground"
    wakes_on = ()

    def __init__(self, wake_every_ns):
        super().__init__()
        self.every = wake_every_ns
        self.updates = []

    def update(self, t):
        self.updates.append(t)
        return []

    def next_wakeup_ns(self):
        return (self.updates[-1] // self.every + 1) * self.every if self.updates else None


class Ticker(Echo):
    def __init__(self):
        super().__init__()
        self.t = None

    def update(self, t):
        self.t = t
        return []

    def next_wakeup_ns(self):
        return self.t + 10


def test_a_participant_that_wakes_only_when_due_is_named_at_its_own_times_and_answers_only_those():
    from interfaces.component import wake_topics
    from tools.runtime.node import SimNode

    bus, seen = _logged_bus()
    flight, ground = Ticker(), Waker(30)
    nodes = [ParticipantNode(flight, bus), ParticipantNode(ground, bus)]
    sim = SimNode(Quiet(), bus, ["flight", "ground"], E, E + 100, 10**12, consumed_topics=set(),
                  wake_topics={"flight": None, "ground": wake_topics(ground)})
    named = []
    while (g := sim.grant()) is not None:
        named.append((g.t_ns - E, tuple(g.participants)))
        for n in nodes:
            while n.grants:
                n.handle_grant(n.grants.popleft())
    # ground: the first grant, its own times (the multiples of 30) and the first grant at the end
    assert named[0] == (0, ("flight", "ground"))
    own = [t for t, who in named[1:] if "ground" in who]
    assert all((E + t) % 30 == 0 for t in own[:-1]) and own[-1] == 100 and len(own) == 4
    assert all(who == ("flight",) for t, who in named[1:] if t not in own)
    assert ground.updates == [E] + [E + t for t in own]
    # every participant received every grant, in order; each answered exactly the grants naming it
    assert nodes[0]._grants_in == nodes[1]._grants_in == len(named)
    requests = [codec.decode(t, p)[0] for t, p in seen if t == "epg/time/request/ground"]
    assert [r.step for r in requests] == [k for k, (_, who) in enumerate(named) if "ground" in who]
    assert sim.inbox.anomalies.counts == {}
    assert nodes[0].run_end is not None and nodes[1].run_end is not None


def test_a_wake_input_names_the_participant_at_once_and_a_request_from_one_not_named_is_refused():
    from tools.runtime.node import SimNode

    bus, seen = _logged_bus()
    sim = SimNode(Quiet(), bus, ["flight", "ground"], E, E + 100, 10**12, consumed_topics={"epg/flight/thrust"},
                  wake_topics={"flight": None, "ground": frozenset({"epg/flight/thrust"})})
    assert sim.grant().participants == ["flight", "ground"]
    for p in ("flight", "ground"):
        bus.publish(f"epg/time/request/{p}", codec.encode(TimeRequestMsg(E, p, 0, E + 50 if p == "flight" else -1, 0,
                                                                         {f"epg/time/request/{p}": 1}), 0, E))
    g = sim.grant()
    assert (g.t_ns, g.participants) == (E + 50, ["flight"])
    forged = TimeRequestMsg(E + 50, "ground", 1, -1, 0, {"epg/time/request/ground": 2})
    bus.publish("epg/time/request/ground", codec.encode(forged, 1, E + 50))
    assert sim.inbox.anomalies.counts == {"request_refused": 1}
    from interfaces.messages import ThrustCommandMsg

    cmd = ThrustCommandMsg(E + 50, 1, E + 60, E + 70, "S", 1, 0.006, "u_cor")
    bus.publish("epg/flight/thrust", codec.encode(cmd, 0, E + 50))
    bus.publish("epg/time/request/flight", codec.encode(
        TimeRequestMsg(E + 50, "flight", 1, E + 90, 1, {"epg/flight/thrust": 1, "epg/time/request/flight": 2}), 1, E + 50))
    g = sim.grant()  # a delta cycle: ground takes the thrust topic, so it is named
    assert (g.t_ns, g.participants) == (E + 50, ["flight", "ground"])


def test_a_restarted_participant_drops_quietly_the_copies_of_what_it_restored():
    bus = InMemoryBus()
    grants = [codec.encode(ClockGrantMsg(E + 10 * k, k, E, E + 100, {"epg/sim/gnss/chaser": k + 1}, ["flight"]), k, E)
              for k in range(3)]
    fixes = [codec.encode(_fix(E + 10 * k, "chaser"), k, E) for k in range(3)]
    history = [("epg/sim/gnss/chaser", fixes[0]), ("epg/sim/clock", grants[0]), ("epg/sim/gnss/chaser", fixes[1]),
               ("epg/sim/clock", grants[1])]
    node = ParticipantNode(Echo(), bus)
    done = node.restore(history)
    assert done["grants"] == 2
    # the simulator held them for this participant's next grant: they come again, then the new ones
    for topic, payload in history + [("epg/sim/gnss/chaser", fixes[2]), ("epg/sim/clock", grants[2])]:
        (node._on_clock if topic == "epg/sim/clock" else node.inbox.put)(topic, payload)
    assert node.inbox.anomalies.counts == {}
    assert [g.step for g in node.grants] == [0, 1, 2]
    node.inbox.put("epg/sim/gnss/chaser", fixes[2])  # a copy of one it did not restore: still told
    assert node.inbox.anomalies.counts == {"input_duplicate": 1}
