"""The zenoh transport: the Bus protocol over an Eclipse Zenoh session (the only zenoh import).

Topology: the simulator's session is a router listening on tcp/127.0.0.1:PORT; every other
process is a client connecting to it (a client's connect timeout of -1 blocks until the
router is up: a natural start barrier). Multicast and gossip scouting are off and the
endpoint is pinned to loopback, so parallel runs never find each other. Publications are
RELIABLE with congestion control BLOCK (DROP, zenoh's default, loses messages under load),
and the time a blocked put may wait before the link is closed is raised from zenoh's 5 s
to a bound (:data:`BLOCK_WAIT_BEFORE_CLOSE_US`) far above anything this system's own
subscribers need (the recorder only enqueues in its callback), which still stops a foreign
slow subscriber from holding the run for good.

Liveliness: each process declares ``epg/alive/<name>``; a process that dies loses its
token at once, which the others see and report by name.
"""
from __future__ import annotations

import json
import os
import threading
from typing import Callable

import zenoh

from interfaces.bus import Callback
from interfaces.topics import ALIVE

#: Bound on how long one blocked put may hold the run (a subscriber too slow to keep up, e.g.
#: 50 ms per message, stalled a run for good with 10 min here): zenoh then closes that
#: subscriber's link and the run goes on. Never a silent loss: a participant whose link is
#: closed loses its liveliness token, which stops the run naming it; the simulator reports
#: every stall longer than a few seconds. ``$EPG_ZENOH_BLOCK_BOUND_S`` overrides it (seconds).
BLOCK_WAIT_BEFORE_CLOSE_US = 30_000_000
BLOCK_BOUND_ENV = "EPG_ZENOH_BLOCK_BOUND_S"


def make_config(mode: str, port: int) -> zenoh.Config:
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    endpoint = [f"tcp/127.0.0.1:{int(port)}"]
    if mode == "router":
        conf.insert_json5("listen/endpoints", json.dumps(endpoint))
    else:
        conf.insert_json5("connect/endpoints", json.dumps(endpoint))
        conf.insert_json5("connect/timeout_ms", "-1")
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    conf.insert_json5("transport/link/tx/queue/congestion_control/block/wait_before_close",
                      str(block_wait_before_close_us()))
    return conf


def block_wait_before_close_us() -> int:
    """The blocked-put bound in microseconds (``$EPG_ZENOH_BLOCK_BOUND_S``, else the default)."""
    text = os.environ.get(BLOCK_BOUND_ENV, "").strip()
    if not text:
        return BLOCK_WAIT_BEFORE_CLOSE_US
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0.01 <= value <= 86_400:
        raise ValueError(f"${BLOCK_BOUND_ENV}={text!r}: give seconds between 0.01 and 86400")
    return int(value * 1e6)


class ZenohBus:
    """Bus over one zenoh session. Use as a context manager: sessions must be closed."""

    def __init__(self, name: str, mode: str, port: int) -> None:
        self.name = name
        self._session = zenoh.open(make_config(mode, port))
        self._pubs: dict[str, zenoh.Publisher] = {}
        self._subs: list = []
        self._token = None
        self._alive: set[str] = set()
        self._alive_cv = threading.Condition()
        self._alive_sub = None
        self._on_death: list[Callable[[str], None]] = []

    def __enter__(self) -> "ZenohBus":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def publish(self, topic: str, payload: bytes) -> None:
        pub = self._pubs.get(topic)
        if pub is None:
            pub = self._pubs[topic] = self._session.declare_publisher(
                topic, congestion_control=zenoh.CongestionControl.BLOCK, reliability=zenoh.Reliability.RELIABLE)
        pub.put(payload)

    def subscribe(self, key_expr: str, callback: Callback) -> None:
        def on_sample(sample) -> None:
            callback(str(sample.key_expr), sample.payload.to_bytes())

        self._subs.append(self._session.declare_subscriber(key_expr, on_sample))

    # ---------------------------------------------------------------- liveliness
    def announce(self) -> None:
        self._token = self._session.liveliness().declare_token(ALIVE.format(name=self.name))

    def watch_alive(self, on_death: Callable[[str], None] | None = None) -> None:
        if on_death:
            self._on_death.append(on_death)

        def on_sample(sample) -> None:
            who = str(sample.key_expr).rsplit("/", 1)[-1]
            with self._alive_cv:
                if sample.kind == zenoh.SampleKind.PUT:
                    self._alive.add(who)
                else:
                    self._alive.discard(who)
                    for cb in self._on_death:
                        cb(who)
                self._alive_cv.notify_all()

        self._alive_sub = self._session.liveliness().declare_subscriber(ALIVE.format(name="*"), on_sample,
                                                                        history=True)

    def alive(self) -> set[str]:
        with self._alive_cv:
            return set(self._alive)

    def wait_alive(self, names: set[str], timeout_s: float) -> set[str]:
        """Wait until every name has a liveliness token; returns the ones still missing."""
        with self._alive_cv:
            self._alive_cv.wait_for(lambda: names <= self._alive, timeout=timeout_s)
            return names - self._alive

    def close(self) -> None:
        if self._session is None:
            return
        for s in self._subs:
            s.undeclare()
        if self._alive_sub is not None:
            self._alive_sub.undeclare()
        if self._token is not None:
            self._token.undeclare()
        for p in self._pubs.values():
            p.undeclare()
        self._session.close()
        self._session = None
