"""A watchdog for a zenoh put that never returns: the process then fails in one line.

A put with congestion control "block" waits while its receiver's queue is full, at most the
blocked-put bound (``transport/link/tx/queue/congestion_control/block/wait_before_close``,
``tools.runtime.zenoh_bus``): zenoh then gives up on that receiver (drops the message for it,
or closes its link) and the put returns.
Under load, with a receiver whose link the bound had closed connecting again, the
simulator's put was seen to wait on a mutex inside zenoh's unicast transport for good
(zenoh issue #1876, "Blocking push can block the router indefinitely"; 5 hangs in ~50 loaded
runs of the slow-subscriber scenario): the run then hung, and once, its flight gone, never
ended. A put still under way well past the bound is that case: nothing in this process can
free it, so :class:`PutWatch` says so in one line on stderr and ends the process (exit
:data:`EXIT_STUCK`); the others see it go, the recorder closes its log as interrupted.

A put that returned after waiting the whole bound is also kept (:attr:`PutWatch.overlong`):
zenoh gave up on a subscriber then, by dropping the message for it or closing its link, and
that subscriber's liveliness token does not always go (seen: the recorder SIGSTOPped, the
run went on to its end with the recorder's messages missing). The run's processes end the
run on it (``tools.runtime.processes``): what was sent is lost for somebody.
"""
from __future__ import annotations

import os
import sys
import threading
import time
from typing import Callable

#: The exit status of a process whose put the watchdog found stuck.
EXIT_STUCK = 1
#: How often the watchdog looks (s of wall time).
POLL_S = 0.5
#: A put that lasted this fraction of the bound or more waited it out: zenoh gave up on a
#: subscriber (dropped the message for it, or closed its link).
LOST_FRACTION = 0.9


def stuck_after_s(bound_s: float) -> float:
    """How long a put may be under way before it counts as stuck: twice the bound after which
    zenoh closes a blocked link, and 10 s more (a loaded machine's scheduling)."""
    return 2.0 * bound_s + 10.0


def _exit_stuck(message: str) -> None:
    print(message, file=sys.stderr, flush=True)
    os._exit(EXIT_STUCK)   # the stuck thread holds zenoh's lock: no orderly shutdown can run


class PutWatch:
    """Times the put under way (:meth:`begin` / :meth:`end`, from the thread that puts) and,
    on a daemon thread, calls ``on_stuck(message)`` once a put has lasted ``stuck_s``
    (default: print the message and exit the process)."""

    def __init__(self, name: str, bound_s: float, on_stuck: Callable[[str], None] = _exit_stuck,
                 stuck_s: float | None = None, poll_s: float = POLL_S) -> None:
        self.name = name
        self.bound_s = bound_s
        self.stuck_s = stuck_after_s(bound_s) if stuck_s is None else stuck_s
        self._on_stuck = on_stuck
        self._poll_s = poll_s
        self._since: float | None = None
        self._key = ""
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        #: The first put that lasted the bound (key, seconds), or None: zenoh then dropped the
        #: message or closed a subscriber's link, so a subscriber of that key lost it.
        self.overlong: tuple[str, float] | None = None

    def begin(self, key: str) -> None:
        """A put to ``key`` starts (the first starts the watchdog thread)."""
        self._key = key
        self._since = time.monotonic()
        if self._thread is None:
            self._thread = threading.Thread(target=self._watch, name=f"{self.name}-put-watch", daemon=True)
            self._thread.start()

    def end(self) -> None:
        since, self._since = self._since, None
        if since is not None and self.overlong is None:
            took = time.monotonic() - since
            if took >= LOST_FRACTION * self.bound_s:
                self.overlong = (self._key, took)

    def close(self) -> None:
        self._stop.set()

    def _watch(self) -> None:
        while not self._stop.wait(self._poll_s):
            since = self._since
            if since is not None and time.monotonic() - since > self.stuck_s:
                self._on_stuck(
                    f"epg {self.name}: a zenoh put to {self._key} has not returned for "
                    f"{time.monotonic() - since:.0f} s, though zenoh closes a link blocked for "
                    f"{self.bound_s:g} s: the transport is stuck (zenoh issue #1876, seen with a "
                    f"subscriber that did not keep up); ending this process")
                return
