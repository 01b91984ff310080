"""The simulator's work-ahead on a worker thread (:class:`AheadOnThread`), for the in-process
run and the zenoh simulator process alike.

The node's ``precompute`` call only queues the integration on one worker thread, and it runs
on across grants; ``update(t)`` of a later grant waits only until the worker has integrated
past ``t``, the thrust commands of ``collect`` (and anything else) until all the work queued
is done. The simulator so integrates the same segments from the same states as in the
synchronous run and gives the same messages bit for bit. The compiled integrator releases
the GIL (``sim.dynamics.integrator``), so the participants' Python code (in-process) or the
node's answers to the transport (zenoh) run meanwhile.
"""
from __future__ import annotations

import collections
import os
import sys
import threading
from concurrent.futures import Future, ThreadPoolExecutor

from interfaces.component import WorksAhead


#: ``0`` in the environment: the simulator integrates ahead in the caller's thread (in-process
#: runs and the zenoh simulator process).
WORK_AHEAD_ENV = "EPG_WORK_AHEAD_THREAD"


class AheadOnThread:
    """A simulator whose work-ahead (``precompute``) runs on one worker thread.

    ``precompute(limit_ns)`` hands the integration to the worker and returns at once. With a
    simulator that offers the work-ahead in steps (``ahead_target_ns``, ``precompute_step``,
    ``integrated_ns``: ``sim.truth.TruthSimulator``) the worker may run on across grants:
    ``update(t)`` waits only until the worker has integrated past ``t`` (the truth's
    contract), ``next_wakeup_ns`` not at all; each ``precompute`` queues the target the
    synchronous call would integrate to, so the segments are the same. Every other call
    (``on_message``, ``reset``, any attribute) and a simulator without steps wait for all
    the work queued, so the simulator sees the synchronous run's state and gives the same
    messages bit for bit. An exception of the worker is raised by the caller's next call
    (or :meth:`close`), in its thread; the worker does nothing after it. :meth:`close` waits
    for the worker and stops its thread (no thread outlives the run).

    GIL hand-offs: the worker needs the GIL for the Python around each compiled integration
    (segment set-up, the next spacecraft, the messages). A thread waiting for the GIL gets it
    after the holder's switch interval, 5 ms by default, about a grant's work of flight and
    ground; while this object lives the interval is at most :data:`SWITCH_INTERVAL_S`
    (restored by :meth:`close`). It only matters while two threads want the GIL.
    """

    #: How far beyond the granted time the worker integrates (ns): 4 h lets it run through the
    #: usual 30-min grants and most 6-h heartbeats without the caller waiting (101-day default
    #: run, 2 idle cores: loop wall 27.8 s at 1 h, 20-22 s at 2-6 h, 24.9 s at 12 h, where the
    #: rollbacks of the 52 firings re-integrate too much); the messages are the same at any.
    WORK_AHEAD_NS = 4 * 3600 * 10**9
    #: The interpreter's GIL switch interval (s) while a worker may be integrating.
    SWITCH_INTERVAL_S = 0.001

    def __init__(self, sim: WorksAhead) -> None:
        self._sim = sim
        self._steps = all(hasattr(sim, a) for a in ("ahead_target_ns", "precompute_step", "integrated_ns"))
        if self._steps and hasattr(sim, "work_ahead_ns"):
            sim.work_ahead_ns = max(sim.work_ahead_ns, self.WORK_AHEAD_NS)
        self._switch_s = sys.getswitchinterval()
        sys.setswitchinterval(min(self._switch_s, self.SWITCH_INTERVAL_S))
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="epg-truth-ahead")
        self._futures: collections.deque[Future] = collections.deque()
        self._cond = threading.Condition()
        self._ready_ns = 0          # integrated up to here by the worker's finished steps
        self._queued_ns: int | None = None  # the last target queued
        self._failed = False
        for attr in ("name", "inputs", "outputs"):
            if hasattr(sim, attr):
                setattr(self, attr, getattr(sim, attr))

    # ---------------------------------------------------------------- worker side
    def _run_steps(self, target_ns: int) -> None:
        if self._failed:
            return
        try:
            while (t := self._sim.precompute_step(target_ns)) is not None:
                with self._cond:
                    self._ready_ns = t
                    self._cond.notify_all()
        except BaseException:
            self._failed = True
            raise

    def _run_whole(self, limit_ns: int) -> None:
        if not self._failed:
            try:
                self._sim.precompute(limit_ns)
            except BaseException:
                self._failed = True
                raise

    def _notify(self, _future) -> None:
        with self._cond:
            self._cond.notify_all()

    # ---------------------------------------------------------------- caller side
    def _submit(self, fn, arg) -> None:
        f = self._pool.submit(fn, arg)
        self._futures.append(f)
        f.add_done_callback(self._notify)   # runs once the future is done (result or exception set)

    def join(self) -> None:
        """Wait for all the work queued; raise the worker's exception here."""
        self._wait(None)
        self._queued_ns = None

    def _wait(self, t_ns: int | None) -> None:
        """Wait until the worker has integrated past ``t_ns`` (a segment starting at ``t_ns``
        may hold a message stamped ``t_ns``, a firing's start; None: all queued work is done)."""
        with self._cond:
            while self._futures and (t_ns is None or self._ready_ns <= t_ns):
                if self._futures[0].done():
                    self._futures.popleft().result()
                else:
                    self._cond.wait()

    def precompute(self, limit_ns: int) -> None:
        if not self._steps:
            self.join()
            self._submit(self._run_whole, limit_ns)
            return
        target = self._sim.ahead_target_ns(limit_ns)   # reads what only the caller writes
        if self._futures:
            if self._queued_ns is not None and target <= self._queued_ns:
                return  # the work queued already gets there
        else:
            self.join()   # raise a failure of finished work before more is queued
            if self._sim.integrated_ns() >= target:
                return    # nothing to integrate at this grant: no thread hand-off
            self._ready_ns = self._sim.integrated_ns()
        self._queued_ns = target
        self._submit(self._run_steps, target)

    def reset(self, t_ns: int) -> None:
        self.join()
        self._sim.reset(t_ns)

    def on_message(self, msg) -> None:
        self.join()
        self._sim.on_message(msg)

    def update(self, t_ns: int) -> list:
        if self._steps:
            self._wait(t_ns)
        else:
            self.join()
        return self._sim.update(t_ns)

    def preview(self, t_ns: int) -> list | None:
        """The simulator's ``preview(t_ns)`` if the worker has integrated past ``t_ns`` (or has
        nothing queued), else None at once: a preview never waits for the worker."""
        if not self._steps or not hasattr(self._sim, "preview"):
            return None
        with self._cond:
            if self._futures and self._ready_ns <= t_ns:
                return None
        return self._sim.preview(t_ns)

    def next_wakeup_ns(self) -> int | None:
        if not self._steps:
            self.join()
        return self._sim.next_wakeup_ns()

    def __getattr__(self, attr: str):
        if attr.startswith("_"):
            raise AttributeError(attr)
        self.join()
        return getattr(self._sim, attr)

    def close(self, pending: BaseException | None = None) -> None:
        """Wait for the worker and end its thread. With ``pending`` (the exception the run is
        already stopping with) a failure of the worker is added to it as a note instead of
        replacing it; without, it is raised."""
        try:
            while self._futures:
                try:
                    self.join()
                except BaseException as exc:
                    if pending is None:
                        raise
                    pending.add_note(f"the truth's work-ahead (worker thread) failed too: {type(exc).__name__}: {exc}")
        finally:
            self._futures.clear()
            self._pool.shutdown(wait=True)
            sys.setswitchinterval(self._switch_s)


def work_ahead_on_thread(sim, overlap: bool | None = None):
    """``sim`` wrapped in :class:`AheadOnThread` when it works ahead and ``overlap`` (None: unless
    ``$EPG_WORK_AHEAD_THREAD`` is 0), else ``sim`` itself; the messages are the same either way."""
    if overlap is None:
        overlap = os.environ.get(WORK_AHEAD_ENV, "1") != "0"
    return AheadOnThread(sim) if overlap and isinstance(sim, WorksAhead) else sim
