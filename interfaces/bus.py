"""The bus protocol, and the in-memory bus used for in-process runs and tests.

A bus moves encoded payloads (bytes) between nodes; it knows nothing of message types
or time. A publication is a frame (:mod:`interfaces.codec`): one payload, or the several a
node publishes on one topic in one step, joined by newlines; every subscriber of a topic
gets the same frames, in publication order, over every bus. Key expressions follow zenoh: ``*`` matches one chunk, ``**`` any number.
Transports (zenoh) implement the same protocol in ``tools/runtime/zenoh_bus.py``.
"""
from __future__ import annotations

import re
from functools import lru_cache
from typing import Callable, Protocol

Callback = Callable[[str, bytes], None]


class Bus(Protocol):
    """A bus may also offer ``publish_many([(topic, payload), ...], defer=())`` (the same
    publications, in order, handed over at once: the zenoh bus bundles them per receiver;
    ``defer``: receivers whose part may wait for their next bundle). One that sets
    ``direct_sections`` also takes ``skip`` (receivers that get none of them) and ``direct``
    (per receiver, sections for it alone): what the time protocol's provisional grants need
    (``tools.runtime.node.SimNode``); the nodes pass them only then."""

    def publish(self, topic: str, payload: bytes) -> None: ...

    def subscribe(self, key_expr: str, callback: Callback) -> None: ...

    def close(self) -> None: ...


@lru_cache(maxsize=None)
def _key_regex(key_expr: str) -> re.Pattern:
    parts = []
    for chunk in key_expr.split("/"):
        if chunk == "**":
            parts.append("(?:[^/]+(?:/[^/]+)*)?")
        elif chunk == "*":
            parts.append("[^/]+")
        else:
            parts.append(re.escape(chunk))
    rx = "/".join(parts).replace("/(?:[^/]+(?:/[^/]+)*)?", "(?:/[^/]+)*")
    return re.compile("^" + rx + "$")


def key_matches(key_expr: str, topic: str) -> bool:
    return bool(_key_regex(key_expr).match(topic))


class InMemoryBus:
    """Synchronous bus: publish() calls every matching subscriber before returning."""

    def __init__(self) -> None:
        self._subs: list[tuple[str, Callback]] = []
        self._route: dict[str, list[Callback]] = {}

    def publish(self, topic: str, payload: bytes) -> None:
        route = self._route.get(topic)
        if route is None:
            route = self._route[topic] = [cb for k, cb in self._subs if key_matches(k, topic)]
        for cb in route:
            cb(topic, payload)

    def subscribe(self, key_expr: str, callback: Callback) -> None:
        self._subs.append((key_expr, callback))
        self._route.clear()

    def close(self) -> None:
        self._subs.clear()
        self._route.clear()
