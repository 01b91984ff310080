"""ZenohBus.latest: the progress display's poll for the newest grant (no callback thread per grant)."""
import time

from tools.cli.runargs import free_port
from tools.runtime.zenoh_bus import ZenohBus


def _poll_until(poll, timeout_s=20.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        got = poll()
        if got is not None:
            return got
        time.sleep(0.01)
    return None


def test_latest_gives_the_newest_sample_once_and_drops_the_older_ones():
    port = free_port()
    with ZenohBus("pytest-router", "router", port) as router:
        with ZenohBus("pytest-observer", "client", port) as observer:
            poll = observer.latest("epg/test/clock")
            assert poll() is None  # nothing published yet
            # The subscription reaches the router before anything is published to it.
            deadline = time.monotonic() + 20.0
            while poll() is None and time.monotonic() < deadline:
                router.publish("epg/test/clock", b"probe")
                time.sleep(0.05)
            time.sleep(0.2)
            while poll() is not None:  # whatever probes are still on their way
                time.sleep(0.05)
            for k in range(50):
                router.publish("epg/test/clock", f"grant {k}".encode())
            router.publish("epg/test/other", b"not watched")
            time.sleep(0.5)  # all 50 are in: the ring kept the last one only
            assert _poll_until(poll) == ("epg/test/clock", b"grant 49")
            assert poll() is None  # each sample is given once
            router.publish("epg/test/clock", b"grant 50")
            assert _poll_until(poll) == ("epg/test/clock", b"grant 50")
