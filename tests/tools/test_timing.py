"""The opt-in CPU timers of `epg bench mission` (tools/runtime/timing.py)."""
import time

from tools.runtime import timing


def _burn(seconds: float) -> None:
    t0 = time.thread_time()
    while time.thread_time() - t0 < seconds:
        pass


def test_nested_calls_are_charged_to_their_own_category_and_the_split_adds_up():
    inner = timing.timed("t-inner", lambda: _burn(0.05))

    def outer_body():
        _burn(0.05)
        inner()
        inner()

    outer = timing.timed("t-outer", outer_body)
    c0 = time.thread_time()
    outer()
    spent = time.thread_time() - c0
    cats = timing.report()["categories"]
    assert cats["t-inner"]["calls"] == 2 and cats["t-outer"]["calls"] == 1
    # exclusive: the outer category holds only its own 0.05 s, the inner one both calls' 0.1 s
    assert 0.1 <= cats["t-inner"]["cpu_s"] < 0.1 + 0.03
    assert 0.05 <= cats["t-outer"]["cpu_s"] < 0.05 + 0.03
    assert abs(cats["t-inner"]["cpu_s"] + cats["t-outer"]["cpu_s"] - spent) < 0.01


def test_an_exception_still_closes_the_timer():
    def fail():
        _burn(0.01)
        raise ValueError("x")

    f = timing.timed("t-fail", fail)
    try:
        f()
    except ValueError:
        pass
    after = timing.timed("t-after", lambda: _burn(0.02))
    after()
    cats = timing.report()["categories"]
    assert cats["t-fail"]["cpu_s"] >= 0.01 and cats["t-after"]["cpu_s"] >= 0.02
    assert cats["t-fail"]["cpu_s"] < 0.01 + 0.02  # the later call is not charged to the failed one
