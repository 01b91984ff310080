"""The recorder's wait for what the RunEnd counts (tools.runtime.processes.drain_counted) ends
at a stop signal: `epg run` sends SIGTERM 2 s after the simulator is gone and kills a recorder
still running 20 s later, so one that waited out its 60 s bound for messages zenoh dropped
(the slow-insider run: an aborted run whose blocked put never reached the recorder) was killed
with its file unfinished, once in a CI run."""
import threading
import time

from tools.runtime.processes import drain_counted


class _MissingOne:
    """A recorder that never gets one of the messages the RunEnd counts."""

    def pending(self) -> int:
        return 0

    def has_all_counted(self) -> bool:
        return False


class _Stop:
    def __init__(self) -> None:
        self.name = None

    def __bool__(self) -> bool:
        return self.name is not None


def test_a_stop_signal_ends_the_wait_for_what_never_comes():
    stop = _Stop()
    threading.Timer(0.2, lambda: setattr(stop, "name", "SIGTERM")).start()
    t0 = time.monotonic()
    drain_counted(_MissingOne(), stop, 30.0, interrupted=False)
    assert time.monotonic() - t0 < 2.0


def test_without_a_signal_the_wait_ends_at_its_bound():
    t0 = time.monotonic()
    drain_counted(_MissingOne(), _Stop(), 0.3, interrupted=False)
    assert 0.25 < time.monotonic() - t0 < 2.0


def test_an_interrupted_run_waits_only_for_the_writer_queue():
    t0 = time.monotonic()
    drain_counted(_MissingOne(), _Stop(), 30.0, interrupted=True)
    assert time.monotonic() - t0 < 0.5
