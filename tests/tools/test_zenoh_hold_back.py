"""ZenohBus.hold_back: the simulator's bundles to the recorder go several as one (by count,
size, wall time, run end or close), with the sections in order; other receivers unaffected."""
import threading
import time

import pytest

from interfaces import topics
from tools.cli.runargs import free_port
from tools.runtime.zenoh_bus import ZenohBus


class _Ear:
    def __init__(self, bus):
        self.got, self.bundles = [], []
        self.lock = threading.Lock()
        bus.subscribe(topics.ROOT, self.on)
        bus.after_bundle(lambda: self.bundles.append(len(self.got)))

    def on(self, topic, payload):
        with self.lock:
            self.got.append((topic, payload))


def _wait(pred, timeout_s=20.0):
    deadline = time.monotonic() + timeout_s
    while not pred() and time.monotonic() < deadline:
        time.sleep(0.02)
    return pred()


def _step(k):
    return [(topics.GNSS["chaser"], b"fixes %d" % k), (topics.CLOCK, b"grant %d" % k)]


def _pair(port):
    sim = ZenohBus("sim", "router", port, bundles="sim")
    others = {n: ZenohBus(n, "client", port, bundles=n) for n in ("flight", "recorder")}
    return sim, others


def test_bundles_go_as_one_by_count_then_at_the_run_end_in_order_and_flight_gets_each_at_once():
    port = free_port()
    sim, others = _pair(port)
    try:
        ears = {n: _Ear(b) for n, b in others.items()}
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
    finally:
        for b in others.values():
            b.close()
        sim.close()


def test_what_waits_goes_when_too_big_after_its_wall_time_and_when_the_bus_closes():
    port = free_port()
    sim, others = _pair(port)
    try:
        rec = _Ear(others["recorder"])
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
    finally:
        for b in others.values():
            b.close()
        sim.close()


def test_bad_limits_are_refused():
    port = free_port()
    with ZenohBus("sim", "router", port, bundles="sim") as sim:
        for bad in ({"bundles": 0}, {"max_bytes": 0}, {"wall_s": 0.0}, {"wall_s": float("nan")}):
            with pytest.raises(ValueError, match="must be positive"):
                sim.hold_back("recorder", **bad)
