"""ZenohBus with bundles: one publication per receiver and step, routed by the components' inputs,
and a sender's sections refused when it does not own their topics (interfaces.bundle); the
simulator's bundles to the recorder held back and sent several as one (ZenohBus.hold_back)."""
import contextlib
import threading
import time

import pytest

from interfaces import bundle, topics
from tools.cli.runargs import free_port
from tools.runtime.zenoh_bus import WATCH_EVERY, ZenohBus

STEP = [(topics.GNSS["target"], b"target fixes"), (topics.GNSS["chaser"], b"chaser fixes"),
        (topics.TRUTH["chaser"], b"truth"), (topics.ILLUMINATION, b"light"), (topics.CLOCK, b"grant 0")]


class _Listener:
    def __init__(self, bus):
        self.got, self.bundles, self.refused = [], [], []
        self.lock = threading.Lock()
        bus.subscribe(topics.ROOT, self.on)
        bus.after_bundle(lambda: self.bundles.append(len(self.got)))
        bus.on_refused(lambda kind, text, topic, payload: self.refused.append((kind, topic, payload)))

    def on(self, topic, payload):
        with self.lock:
            self.got.append((topic, payload))


def _wait(pred, timeout_s=20.0):
    deadline = time.monotonic() + timeout_s
    while not pred() and time.monotonic() < deadline:
        time.sleep(0.02)
    return pred()


def test_each_receiver_gets_one_bundle_a_step_with_exactly_the_topics_it_takes():
    port = free_port()
    with ZenohBus("sim", "router", port, bundles="sim") as sim:
        buses = {n: ZenohBus(n, "client", port, bundles=n) for n in ("flight", "ground", "recorder")}
        try:
            ears = {n: _Listener(b) for n, b in buses.items()}
            time.sleep(0.5)  # the subscriptions reach the router
            sim.publish_many(STEP)
            assert _wait(lambda: all(e.bundles for e in ears.values()))
            time.sleep(0.3)
            # flight never sees the target's fixes nor the truth; ground takes both spacecraft's fixes
            assert ears["flight"].got == [STEP[1], STEP[3], STEP[4]]
            assert ears["ground"].got == [STEP[0], STEP[1], STEP[4]]
            assert ears["recorder"].got == STEP
            assert all(e.bundles == [len(e.got)] for e in ears.values())  # one bundle each, after its sections
        finally:
            for b in buses.values():
                b.close()


def test_a_section_on_a_topic_the_sender_does_not_own_is_refused_and_the_rest_delivered():
    port = free_port()
    with ZenohBus("sim", "router", port, bundles="sim") as sim, \
            ZenohBus("flight", "client", port, bundles="flight") as flight:
        ear = _Listener(flight)
        time.sleep(0.5)
        # under ground's key: the clock and flight's telemetry are not ground's, its time request is
        forged = bundle.pack([(topics.CLOCK, b"forged grant"), (topics.TIME_REQUEST["ground"], b"x"),
                              (topics.TELEMETRY, b"flight's")])
        sim._session.put(bundle.key("ground", "flight"), forged)
        sim._session.put(bundle.key("ground", "flight"), b'[["a",9]]\nshort')  # lengths that do not add up
        sim.publish(topics.CLOCK, b"grant 0")
        assert _wait(lambda: len(ear.got) == 2 and len(ear.refused) == 3)
        time.sleep(0.2)
        assert ear.got == [(topics.TIME_REQUEST["ground"], b"x"), (topics.CLOCK, b"grant 0")]
        assert [(k, t) for k, t, _ in ear.refused] == [
            ("input_forged_section", topics.CLOCK), ("input_forged_section", topics.TELEMETRY),
            ("input_bad_bundle", bundle.key("ground", "flight"))]
        assert ear.refused[0][2] == b"forged grant"  # the refused bytes, for the recorder's rejected record
        assert flight.refused == {"input_forged_section": 2, "input_bad_bundle": 1}


def test_latest_with_bundles_gives_the_newest_section_of_the_key_only():
    port = free_port()
    with ZenohBus("sim", "router", port, bundles="sim") as sim, \
            ZenohBus("monitor", "client", port, bundles="watch") as mon:
        poll = mon.latest(topics.CLOCK)
        deadline = time.monotonic() + 20.0
        while poll() is None and time.monotonic() < deadline:
            sim.publish(topics.CLOCK, b"probe")
            time.sleep(0.05)
        time.sleep(0.3)
        while poll() is not None:
            time.sleep(0.05)
        # The display is sent one step's clock in WATCH_EVERY (it shows the newest), and the run end.
        start = sim._watch_steps
        n = 2 * WATCH_EVERY + 5
        for k in range(n):
            sim.publish_many([(topics.GNSS["chaser"], b"fixes"), (topics.CLOCK, f"grant {k}".encode())])
        time.sleep(0.5)
        newest = max(k for k in range(n) if (start + k + 1) % WATCH_EVERY == 0)
        assert poll() == (topics.CLOCK, f"grant {newest}".encode())
        assert poll() is None
        ends = mon.latest(topics.RUN_END)
        sim.publish_many([(topics.CLOCK, b"last grant"), (topics.RUN_END, b"the end")])
        deadline = time.monotonic() + 10.0
        while (got := ends()) is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert got == (topics.RUN_END, b"the end")


def test_a_deferred_receiver_gets_its_sections_with_its_next_bundle_in_order():
    port = free_port()
    with ZenohBus("sim", "router", port, bundles="sim") as sim:
        buses = {n: ZenohBus(n, "client", port, bundles=n) for n in ("flight", "ground")}
        try:
            ears = {n: _Listener(b) for n, b in buses.items()}
            time.sleep(0.5)
            step1 = [(topics.GNSS["target"], b"fixes 1"), (topics.CLOCK, b"grant 1")]
            step2 = [(topics.GNSS["target"], b"fixes 2"), (topics.CLOCK, b"grant 2")]
            sim.publish_many(step1, defer=("ground",))   # the grant leaves ground out
            assert _wait(lambda: ears["flight"].bundles)
            time.sleep(0.3)
            assert ears["ground"].got == [] and ears["flight"].got == [step1[1]]
            sim.publish_many(step2)
            assert _wait(lambda: ears["ground"].bundles)
            time.sleep(0.2)
            assert ears["ground"].got == step1 + step2 and ears["ground"].bundles == [4]  # one bundle, held ones first
        finally:
            for b in buses.values():
                b.close()


def test_the_recorder_gets_the_participants_sections_through_the_simulator_checked_as_if_sent_to_it():
    port = free_port()
    with ZenohBus("sim", "router", port, bundles="sim") as sim, \
            ZenohBus("flight", "client", port, bundles="flight") as flight, \
            ZenohBus("recorder", "client", port, bundles="recorder") as recorder:
        at_sim, at_rec = _Listener(sim), _Listener(recorder)
        steps = []
        # the node's next step, issued where the answer arrives: it carries the relay
        sim.after_bundle(lambda: steps.append(1) or (sim.publish_many([(topics.CLOCK, b"grant 1")])
                                                     if len(steps) == 1 else None))
        time.sleep(0.5)
        mine = [(topics.TELEMETRY, b"telemetry"), (topics.TIME_REQUEST["flight"], b"request")]
        flight.publish_many(mine)   # one bundle, to the simulator only
        assert _wait(lambda: at_rec.bundles)
        time.sleep(0.2)
        assert at_rec.got == mine + [(topics.CLOCK, b"grant 1")] and at_rec.bundles == [3]
        # a forged section inside a bundle under flight's own key (its credentials in a rogue's hands);
        # no step of the simulator's takes it: relayed at once, refused by both
        flight._session.put(bundle.key("flight", "sim"), bundle.pack([(topics.CLOCK, b"forged grant")]))
        assert _wait(lambda: at_rec.refused and at_sim.refused)
        assert [(k, t) for k, t, _ in at_rec.refused] == [("input_forged_section", topics.CLOCK)]
        assert [(k, t) for k, t, _ in at_sim.refused] == [("input_forged_section", topics.CLOCK)]
        assert at_rec.got == mine + [(topics.CLOCK, b"grant 1")] and at_sim.got == mine


def test_deferred_sections_are_sent_anyway_before_they_would_make_a_huge_bundle(monkeypatch):
    from tools.runtime import zenoh_bus

    monkeypatch.setattr(zenoh_bus, "MAX_HELD_BYTES", 25)
    port = free_port()
    with ZenohBus("sim", "router", port, bundles="sim") as sim, \
            ZenohBus("ground", "client", port, bundles="ground") as ground:
        ear = _Listener(ground)
        time.sleep(0.5)
        steps = [[(topics.GNSS["target"], b"fixes %d" % k), (topics.CLOCK, b"grant %d" % k)] for k in range(3)]
        for step in steps:   # 14 bytes a step: the second would pass 25
            sim.publish_many(step, defer=("ground",))
        assert _wait(lambda: ear.bundles)
        time.sleep(0.3)
        assert ear.got == steps[0] + steps[1] and ear.bundles == [4]   # the third is held
        sim.publish_many([(topics.CLOCK, b"grant 3")])
        assert _wait(lambda: len(ear.bundles) == 2)
        assert ear.got == steps[0] + steps[1] + steps[2] + [(topics.CLOCK, b"grant 3")]


def test_a_coalesced_receiver_gets_what_one_received_bundles_steps_publish_as_one_bundle():
    """The simulator's pump may commit several grants on one answer: the recorder (coalesced)
    gets their sections in one bundle, in order, after the pump; the flight gets each at once;
    what is published off the receiving thread (the first grant, an abort) is not held."""
    port = free_port()
    with ZenohBus("sim", "router", port, bundles="sim") as sim, \
            ZenohBus("flight", "client", port, bundles="flight") as flight, \
            ZenohBus("recorder", "client", port, bundles="recorder") as recorder:
        sim.coalesce(("recorder",))
        _Listener(sim)
        at_flight, at_rec = _Listener(flight), _Listener(recorder)
        grants = [(topics.CLOCK, b"grant %d" % k) for k in (1, 2, 3)]
        pumps = []

        def pump():   # three grants issued where one answer arrived
            pumps.append(1)
            if len(pumps) == 1:
                for g in grants:
                    sim.publish_many([g])
        sim.after_bundle(pump)
        time.sleep(0.5)
        sim.publish_many([(topics.CLOCK, b"grant 0")])   # off the receiving thread: at once
        assert _wait(lambda: at_rec.bundles == [1] and at_flight.bundles == [1])
        answer = [(topics.TIME_REQUEST["flight"], b"request")]
        flight.publish_many(answer)
        assert _wait(lambda: len(at_rec.bundles) == 2 and len(at_flight.bundles) == 4)
        time.sleep(0.3)
        assert at_rec.got == [(topics.CLOCK, b"grant 0")] + answer + grants   # the relayed answer, then the steps
        assert at_rec.bundles == [1, 5]                                        # one bundle for the pump
        assert at_flight.got == [(topics.CLOCK, b"grant 0")] + grants and at_flight.bundles == [1, 2, 3, 4]


# ---------------------------------------------------------------- hold_back
def _step(k):
    return [(topics.GNSS["chaser"], b"fixes %d" % k), (topics.CLOCK, b"grant %d" % k)]


@contextlib.contextmanager
def _sim_flight_recorder():
    """A simulator (router) with a flight and a recorder (clients), all closed after."""
    port = free_port()
    sim = ZenohBus("sim", "router", port, bundles="sim")
    others = {n: ZenohBus(n, "client", port, bundles=n) for n in ("flight", "recorder")}
    try:
        yield sim, others
    finally:
        for b in others.values():
            b.close()
        sim.close()


def test_bundles_go_as_one_by_count_then_at_the_run_end_in_order_and_flight_gets_each_at_once():
    with _sim_flight_recorder() as (sim, others):
        ears = {n: _Listener(b) for n, b in others.items()}
        time.sleep(0.5)   # the subscriptions reach the router
        sim.hold_back("recorder", bundles=3, max_bytes=1 << 20, wall_s=600.0)
        steps = [_step(k) for k in range(5)]
        for step in steps:
            sim.publish_many(step)
        assert _wait(lambda: len(ears["flight"].bundles) == 5)
        assert _wait(lambda: ears["recorder"].bundles)
        time.sleep(0.3)
        assert ears["recorder"].bundles == [6]                       # the first three, as one
        assert ears["recorder"].got == steps[0] + steps[1] + steps[2]
        end = [(topics.RUN_END, b"the end")]
        sim.publish_many(end)                                        # a run end sends what waits, at once
        assert _wait(lambda: len(ears["recorder"].bundles) == 2)
        assert ears["recorder"].got == [s for step in steps for s in step] + end
        assert ears["recorder"].bundles == [6, 11]
        assert ears["flight"].bundles == [2, 4, 6, 8, 10, 11]


def test_what_waits_goes_when_too_big_after_its_wall_time_and_when_the_bus_closes():
    with _sim_flight_recorder() as (sim, others):
        rec = _Listener(others["recorder"])
        time.sleep(0.5)
        sim.hold_back("recorder", bundles=100, max_bytes=20, wall_s=600.0)
        sim.publish_many(_step(0))            # 14 bytes: waits ...
        sim.publish_many(_step(1))            # ... 28: both go at once
        assert _wait(lambda: rec.bundles == [4])
        sim.hold_back("recorder", bundles=100, max_bytes=1 << 20, wall_s=0.1)
        sim.publish_many(_step(2))            # goes after its wall time
        assert _wait(lambda: rec.bundles == [4, 6])
        sim.hold_back("recorder", bundles=100, max_bytes=1 << 20, wall_s=600.0)
        time.sleep(0.3)                       # (the sender thread takes the new wall time)
        sim.publish_many(_step(3))
        time.sleep(0.3)
        assert rec.bundles == [4, 6]          # held ...
        sim.close()                           # ... until the bus closes
        assert _wait(lambda: rec.bundles == [4, 6, 8])
        assert rec.got == [s for k in range(4) for s in _step(k)]


def test_bad_limits_are_refused():
    port = free_port()
    with ZenohBus("sim", "router", port, bundles="sim") as sim:
        for bad in ({"bundles": 0}, {"max_bytes": 0}, {"wall_s": 0.0}, {"wall_s": float("nan")}):
            with pytest.raises(ValueError, match="must be positive"):
                sim.hold_back("recorder", **bad)
