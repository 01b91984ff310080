"""The in-process run's work-ahead on a worker thread (tools.runtime.work_ahead.AheadOnThread).

The truth integrates ahead on one worker thread while flight and ground handle the grant;
the simulator's next call waits for it. Properties: the log is the synchronous run's, bit for
bit (payloads and log times of every record, firings and their rollbacks included); the
work-ahead really runs on another thread, and the compiled integrator releases the GIL meanwhile;
an exception of the worker surfaces in the caller's thread (never lost); no thread outlives a
run, whether it ends normally, by an error or by Ctrl-C.
"""
from __future__ import annotations

import json
import pathlib
import sys
import threading

import pytest

from interfaces.scenario import load
from tools.runtime import mcap_io
from tools.runtime.inprocess import run_in_process
from tools.runtime.work_ahead import AheadOnThread

SHORT = pathlib.Path(__file__).resolve().parents[2] / "scenarios" / "short_setup.yaml"


def _ahead_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name.startswith("epg-truth-ahead")]


def _records(path) -> list[tuple[str, bytes, int]]:
    return [(topic, bytes(data), log_ns) for topic, data, log_ns, _ in mcap_io.iter_raw(str(path))]


@pytest.fixture(scope="module")
def short_runs(tmp_path_factory):
    """The 3-day ellipse-setup mission (firings: thrust commands reach a truth that has
    integrated ahead) with the work-ahead on the worker thread and in the caller's."""
    from sim.truth import TruthSimulator

    sc = load(SHORT).with_overrides(days=1.5)
    out = {}
    for overlap in (True, False):
        d = tmp_path_factory.mktemp(f"overlap-{overlap}")
        rollbacks = []
        orig = TruthSimulator._roll_back
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(TruthSimulator, "_roll_back", lambda self, t: (rollbacks.append(t), orig(self, t))[1])
            out[overlap] = (run_in_process(sc, d, overlap=overlap), d / "log.mcap", rollbacks)
    return out


def test_worker_thread_run_gives_the_synchronous_runs_messages_bit_for_bit(short_runs):
    (f_thread, log_thread, rb_thread), (f_sync, log_sync, rb_sync) = short_runs[True], short_runs[False]
    a, b = _records(log_thread), _records(log_sync)
    assert len(a) == len(b) and a == b
    assert f_thread["published"] == f_sync["published"] and f_thread["steps"] == f_sync["steps"]
    assert any(t == "epg/sim/thruster" for t, _, _ in a)  # firings were flown ...
    # ... commanded into integrated-ahead time (rollbacks): the worker integrates further ahead
    # (AheadOnThread.WORK_AHEAD_NS), so it rolls back at least where the caller's run did
    assert rb_sync and set(rb_sync) <= set(rb_thread) and len(rb_thread) > len(rb_sync)
    assert f_thread["count_check"]["ok"]
    assert not _ahead_threads()


def test_the_work_ahead_runs_on_another_thread(monkeypatch, tmp_path):
    from sim.truth import TruthSimulator

    seen = set()
    orig = TruthSimulator.precompute_step

    def precompute_step(self, target_ns):
        seen.add(threading.get_ident())
        return orig(self, target_ns)

    monkeypatch.setattr(TruthSimulator, "precompute_step", precompute_step)
    switch_s = sys.getswitchinterval()
    run_in_process(load(SHORT).with_overrides(days=0.1), tmp_path, record=False)
    assert seen and threading.get_ident() not in seen
    assert not _ahead_threads()
    assert sys.getswitchinterval() == switch_s   # the GIL switch interval is the caller's again


def test_the_compiled_integrator_releases_the_gil():
    from sim.dynamics import integrator

    for fn in (integrator.integrate, integrator.sun_and_lit):
        assert fn.targetoptions.get("nogil") is True, fn


class _Boom(RuntimeError):
    pass


class _FakeSim:
    """A simulator whose work-ahead fails on its ``fail_at``-th call."""

    name = "sim"
    inputs = ()
    outputs = ()

    def __init__(self, fail_at: int) -> None:
        self.calls = []
        self.fail_at = fail_at

    def reset(self, t_ns):
        self.calls.append(("reset", t_ns))

    def on_message(self, msg):
        self.calls.append(("on_message", msg))

    def update(self, t_ns):
        self.calls.append(("update", t_ns))
        return []

    def next_wakeup_ns(self):
        return None

    def precompute(self, limit_ns):
        self.calls.append(("precompute", limit_ns))
        if sum(c[0] == "precompute" for c in self.calls) == self.fail_at:
            raise _Boom("integration failed on the worker")


def test_an_exception_in_the_worker_is_raised_by_the_next_call():
    sim = _FakeSim(fail_at=2)
    ahead = AheadOnThread(sim)
    ahead.precompute(10)
    assert ahead.update(1) == []
    ahead.precompute(20)
    with pytest.raises(_Boom, match="on the worker"):
        ahead.on_message("cmd")
    assert ("on_message", "cmd") not in sim.calls   # the simulator is not touched after the failure
    ahead.close()
    assert not _ahead_threads()


def test_close_raises_a_pending_worker_exception_or_notes_it_on_the_run_s_own():
    ahead = AheadOnThread(_FakeSim(fail_at=1))
    ahead.precompute(10)
    with pytest.raises(_Boom):
        ahead.close()
    assert not _ahead_threads()
    ahead = AheadOnThread(_FakeSim(fail_at=1))
    ahead.precompute(10)
    stop = KeyboardInterrupt()
    ahead.close(pending=stop)
    assert any("work-ahead" in n and "integration failed on the worker" in n for n in stop.__notes__)
    assert not _ahead_threads()


def test_a_failing_work_ahead_fails_the_run_in_the_callers_thread(monkeypatch, tmp_path):
    from sim.truth import TruthSimulator

    calls = {"n": 0}
    orig = TruthSimulator.precompute_step

    def precompute_step(self, target_ns):
        calls["n"] += 1
        if calls["n"] == 5:
            raise _Boom("integration failed on the worker")
        return orig(self, target_ns)

    monkeypatch.setattr(TruthSimulator, "precompute_step", precompute_step)
    with pytest.raises(_Boom):
        run_in_process(load(SHORT).with_overrides(days=0.2), tmp_path, record=False)
    assert calls["n"] == 5 and not _ahead_threads()


def test_ctrl_c_closes_the_log_and_leaves_no_thread(tmp_path):
    def progress(done_ns, total_ns, step):
        if step == 20:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_in_process(load(SHORT).with_overrides(days=0.5), tmp_path, progress=progress)
    assert not _ahead_threads()
    meta = mcap_io.read_metadata(str(tmp_path / "log.mcap"))
    assert json.loads(meta["count_check"]["run_end_status"]) == "interrupted"


class _StepSim:
    """A simulator with the work-ahead in steps (the truth's contract), each step of 100 ns
    held at a gate so the test decides when the worker gets on."""

    name = "sim"
    inputs = ()
    outputs = ()
    SEG = 100

    def __init__(self) -> None:
        self.t_end, self.now = 100, 50
        self.gate = threading.Event()
        self.log = []

    def reset(self, t_ns):
        pass

    def ahead_target_ns(self, limit_ns):
        return min(limit_ns, self.now + self.SEG)

    def integrated_ns(self):
        return self.t_end

    def precompute(self, limit_ns):  # pragma: no cover - the steps are used
        raise AssertionError("the runner uses the steps")

    def precompute_step(self, target_ns):
        if self.t_end >= target_ns:
            return None
        assert self.gate.wait(10)
        self.t_end += self.SEG
        self.log.append(("step", self.t_end))
        return self.t_end

    def update(self, t_ns):
        self.log.append(("update", t_ns, self.t_end))
        self.now = t_ns
        return []

    def on_message(self, msg):
        self.log.append(("on_message", self.t_end))

    def next_wakeup_ns(self):
        return None


def test_update_before_the_integrated_end_does_not_wait_for_the_worker():
    sim = _StepSim()
    ahead = AheadOnThread(sim)
    ahead.precompute(10**9)            # target 150: one step, held at the gate
    assert ahead.next_wakeup_ns() is None
    ahead.update(60)                   # before the integrated end (100): no wait, gate still shut
    assert sim.log == [("update", 60, 100)]
    ahead.precompute(10**9)            # target 160, queued behind (the synchronous call's target)
    assert len(ahead._futures) == 2
    ahead.precompute(10**9)            # target 160 again: already queued
    assert len(ahead._futures) == 2
    threading.Timer(0.05, sim.gate.set).start()
    ahead.update(100)                  # a segment starting at 100 may hold a message at 100: waits
    assert sim.log[1:] == [("step", 200), ("update", 100, 200)]
    ahead.on_message("cmd")            # everything else waits for all the work queued
    assert sim.log[-1] == ("on_message", 200)
    ahead.close()
    assert not _ahead_threads()


def test_the_environment_can_keep_the_work_ahead_in_the_callers_thread(monkeypatch, tmp_path):
    from sim.truth import TruthSimulator

    seen = set()
    orig = TruthSimulator.precompute

    def precompute(self, limit_ns):
        seen.add(threading.get_ident())
        return orig(self, limit_ns)

    monkeypatch.setattr(TruthSimulator, "precompute", precompute)
    monkeypatch.setenv("EPG_WORK_AHEAD_THREAD", "0")
    run_in_process(load(SHORT).with_overrides(days=0.1), tmp_path, record=False)
    assert seen == {threading.get_ident()}
