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
        node.handle_grant(ClockGrantMsg(E + 5, 0, E, E + 10, counts))
        first = list(comp.seen)
        node.handle_grant(ClockGrantMsg(E + 5, 1, E, E + 10, {"epg/sim/gnss/target": 2, "epg/sim/gnss/chaser": 2}))
        results.append((first, list(comp.seen)))
    assert all(r == results[0] for r in results)
    first, everything = results[0]
    assert first == [(E + 1, "chaser"), (E + 2, "target")]  # seq 0 of each topic, sorted by time
    assert everything[2:] == [(E + 1, "target"), (E + 3, "chaser")]


def test_a_counted_message_that_never_arrived_is_an_error():
    node = ParticipantNode(Echo(), InMemoryBus())
    with pytest.raises(ProtocolError, match="gnss/chaser: 0/1"):
        node.handle_grant(ClockGrantMsg(E, 0, E, E + 10, {"epg/sim/gnss/chaser": 1}))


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
    node.handle_grant(ClockGrantMsg(E, 0, E, E + 10, {}))
    node.handle_grant(ClockGrantMsg(E, 1, E, E + 10, {}))  # same time, nothing new
    assert comp.updates == 1
    node.handle_grant(ClockGrantMsg(E + 5, 2, E, E + 10, {}))
    assert comp.updates == 2


def test_only_messages_another_component_consumes_call_for_a_delta_cycle():
    from interfaces.messages import FlightTelemetryMsg, UplinkFrameMsg
    from tools.runtime import composition

    consumed = composition.consumed_topics()
    assert registry.topics_of(UplinkFrameMsg)[0] in consumed  # the flight reacts to uplinks at once
    assert registry.topics_of(FlightTelemetryMsg)[0] not in consumed  # only the log reads telemetry
    assert "epg/flight/thrust" in consumed and "epg/sim/gnss/chaser" in consumed
