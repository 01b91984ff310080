"""One-process run: the same components and nodes over the in-memory bus.

Used for fast tests and Monte Carlo. It produces the same messages, byte for byte, as the
three-process zenoh run of the same scenario and seed (tests/integration checks this).

Overlap: the simulator integrates ahead on one worker thread while flight and ground work on
the grant (:mod:`tools.runtime.work_ahead`), as the zenoh simulator process does.
"""
from __future__ import annotations

import pathlib
import subprocess
import sys
import time
from typing import Callable, Iterable

from interfaces import manifest as manifest_mod
from interfaces import topics
from interfaces.bus import InMemoryBus
from interfaces.scenario import Scenario
from tools.runtime import composition
from tools.runtime.gc_tuning import run_gc
from tools.runtime.mcap_io import MemoryLogWriter
from tools.runtime.node import ParticipantNode, SimNode
from tools.runtime.recorder import Recorder
from tools.runtime.work_ahead import work_ahead_on_thread


def run_in_process(scenario: Scenario, out_dir: str | pathlib.Path, command_line: list[str] | None = None,
                   progress: Callable[[int, int, int], None] | None = None, record: bool = True,
                   memory_topics: Iterable[str] | None = None, overlap: bool | None = None,
                   warm_kernels: bool = True) -> dict:
    """Run a scenario in this process; write OUT/log.mcap. Returns run facts (counts, steps, wall time).

    ``memory_topics``: write no file; the recorder (the same count check) keeps only these
    topics' payloads and the metadata in memory, returned as ``facts["log_parts"]`` in the form
    of ``mcap_io.read_log`` (for a campaign run whose log would be deleted unread).
    ``overlap``: integrate ahead on a worker thread while flight and ground work
    (:class:`AheadOnThread`; the same messages either way); False: in this thread; None (the
    default): on the thread unless the environment sets ``EPG_WORK_AHEAD_THREAD=0`` (to compare
    both on one machine: it pays only with a core to spare).
    ``warm_kernels``: on a cold numba cache (the first run of a checkout), compile the ground's
    kernels in a child process while this one compiles the truth's (:func:`_warm_beside`;
    a campaign passes False: one mission per core already fills the machine).
    """
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    wall0 = time.perf_counter()
    warming = _warm_beside() if warm_kernels else None
    try:
        with run_gc():   # the collector's passes out of the loop's way (tools.runtime.gc_tuning)
            return _run(scenario, out, command_line, progress, record, memory_topics, overlap, wall0)
    finally:
        if warming is not None and warming.poll() is None:   # a short run: leave nothing behind
            warming.kill()
            warming.wait()


def _warm_beside() -> subprocess.Popen | None:
    """On a cold numba cache, the cold participant's warmer (``python -m ground.warm``,
    :data:`composition.KERNEL_WARMERS`: only the ground has one) in a child process (its output
    discarded: the kernel's own first call reports as before), else None. Compiling in the
    child caches the kernels on disk; this process's first call of each loads them from
    there, or, if it comes first, compiles it itself (no result changes either way)."""
    cold = [n for n in composition.PARTICIPANTS if composition.cold_kernels(n)]
    if not cold:
        return None
    return subprocess.Popen([sys.executable, "-m", composition.KERNEL_WARMERS[cold[0]]], stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _run(scenario, out, command_line, progress, record, memory_topics, overlap, wall0) -> dict:
    bus = InMemoryBus()
    recorder = None
    if record:
        manifest = manifest_mod.build(scenario, command_line, mode="in-process")
        mem = None if memory_topics is None else MemoryLogWriter(manifest, memory_topics)
        recorder = Recorder(None if mem else str(out / "log.mcap"), manifest, threaded=False,
                            validate=False, writer=mem)  # only this process's encoder publishes here
        bus.subscribe(topics.ROOT, recorder.on_payload)
    parts = [ParticipantNode(composition.build_participant(n, scenario), bus) for n in composition.PARTICIPANTS]
    sim = composition.build_sim(scenario)
    ahead = work_ahead_on_thread(sim, overlap)
    ahead = ahead if ahead is not sim else None
    try:
        simnode = SimNode(ahead or sim, bus, list(composition.PARTICIPANTS), scenario.epoch_ns,
                          scenario.end_ns, composition.HEARTBEAT_NS,
                          consumed_topics=composition.consumed_topics(), wake_topics=composition.wake_topics())
        while True:
            grant = simnode.grant()
            if grant is None:
                break
            for p in parts:
                while p.grants:  # (the grants that name it: every participant receives each)
                    p.handle_grant(p.grants.popleft())
            if progress:
                progress(grant.t_ns - scenario.epoch_ns, scenario.end_ns - scenario.epoch_ns, grant.step)
    except BaseException as exc:
        if ahead:
            ahead.close(pending=exc)
        if isinstance(exc, KeyboardInterrupt) and recorder:  # Ctrl-C: finish the log with what was recorded
            recorder.close(interrupted="interrupted (SIGINT) in the in-process run")
        raise
    if ahead:
        ahead.close()
    wall = time.perf_counter() - wall0
    facts = {"steps": simnode.step_no, "wall_s": wall, "published": simnode.run_end.published,
             "sim_days": (scenario.end_ns - scenario.epoch_ns) / 86400e9}
    if recorder:
        check = recorder.close({"wall_s": f"{wall:.3f}", "steps": str(simnode.step_no)})
        facts["count_check"] = check
        if memory_topics is not None:
            facts["log_parts"] = recorder.writer.log_parts()
    return facts
