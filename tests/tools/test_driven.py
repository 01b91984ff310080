"""processes._Driven and _watch: a node run on the transport's receiving thread, the main thread watching."""
import threading
import time

import pytest

from tools.runtime.node import ProtocolError
from tools.runtime.processes import PeerDied, _Driven, _watch


class _NoStop:
    name = None

    def __bool__(self):
        return False


def _check():
    pass


def test_steps_run_only_once_started_and_not_after_a_halt():
    calls = []
    d = _Driven(lambda: calls.append(1) or False)
    d.pump()
    assert calls == []            # not started: a bundle before the start does nothing
    d.start()
    d.pump()
    assert calls == [1, 1]
    d.halt()
    d.pump()
    assert calls == [1, 1] and not d.done.is_set()


def test_a_failing_step_ends_it_and_keeps_the_exception_for_the_main_thread():
    d = _Driven(lambda: 1 / 0)
    d.start()
    assert d.done.is_set() and isinstance(d.failure, ZeroDivisionError)
    d.pump()  # nothing more after the failure


def test_watch_times_out_when_the_awaited_step_does_not_change():
    d = _Driven(lambda: False)
    d.start()
    t0 = time.monotonic()
    with pytest.raises(ProtocolError, match="timed out after 1 s waiting for requests of grant 300"):
        _watch(d, _check, _NoStop(), lambda: (300, "requests of grant 300"), timeout_s=0.6)
    assert 0.6 <= time.monotonic() - t0 < 3.0   # (a step number above 256: compared by value)


def test_watch_does_not_time_out_while_the_clock_is_held_for_a_restarting_peer():
    d = _Driven(lambda: False)
    d.start()

    def check():
        pass
    check.holding = lambda: True
    threading.Timer(1.2, d.done.set).start()
    _watch(d, check, _NoStop(), lambda: (7, "requests of grant 7"), timeout_s=0.5)  # returns when done


def test_watch_runs_the_step_when_poked_and_a_peer_leaving_after_the_end_is_no_failure():
    finished = threading.Event()
    d = _Driven(lambda: finished.is_set())
    d.start()

    def check():
        if finished.is_set():
            raise PeerDied("the flight process is gone")
    threading.Timer(0.3, lambda: (finished.set(), d.poke())).start()
    _watch(d, check, _NoStop(), lambda: None, timeout_s=30)
    assert d.done.is_set() and d.failure is None
