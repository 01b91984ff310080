"""Where the time goes: opt-in CPU timers per category, for `epg bench mission`.

Off unless the environment variable ``EPG_TIMING_DIR`` names a folder; then
:func:`install` (called by the command line before a command runs) wraps, at class
level, the calls of the parts this process runs, and at exit the process writes
``DIR/<process>.json``::

    {"process": "sim", "cpu_s": 12.3, "user_s": ..., "system_s": ...,
     "categories": {"truth": {"cpu_s": 4.1, "calls": 1234}, ...},
     "first_grant_s": 1.9, "startup_cpu_s": 1.4, "walls": {...}, "facts": {...}}

Categories (exclusive thread CPU time: a call nested in another is charged to its own
category, not to the caller's): ``truth`` (the simulator component), ``flight``,
``ground`` (the participant components), ``codec`` (JSON encode and decode),
``transport`` (bus publish and subscriber callbacks, zenoh's Python side), ``recorder``
(the recorder's intake, batching and MCAP writing), ``node`` (the time protocol's bookkeeping), ``post-run`` (summary and
report). ``cpu_s`` is the whole process (every thread, zenoh's own included, from
``os.times``), so ``cpu_s - sum(categories)`` is start-up, zenoh's threads and the rest.

Stages (``stages``, post-run only): ``post-run`` and its parts ``summary`` (reading the log,
the dense trajectory, the figures), ``safety`` (``epg run --safety``) and ``report``, each with
wall, process CPU and the CPU of its forked workers (``children_cpu_s``), which neither the
categories nor ``cpu_s`` include.

Wall timers (``walls``): ``wait`` (a node waiting for its peers), ``truth.advance``
(integration on the critical path, after the participants answered) and
``truth.precompute`` (integration ahead while they work: ``precompute``, or its steps on the
simulator's worker thread, ``tools/runtime/work_ahead.py``) and ``truth.wait`` (the
simulator's main thread waiting for that worker); they measure the lockstep's overlap. ``loop_wall_s`` (the simulator): first grant to the run end. ``first_grant_s``: wall seconds from the process's creation to its first grant
(or, for the recorder, its first message); ``startup_cpu_s`` the CPU it spent until then.

The timers read the thread CPU clock (about 0.3-0.7 us a read): a 101-day run makes
some 5 million reads, a few per cent of the run's CPU, which the benchmark reports; their wall
cost is larger (the in-process 101-day loop: ~12 s without them, ~15 s with them, 2026-12-15),
so with :data:`SPLIT_ENV` ``=0`` only the marks (first grant, run end), the post-run stages
and the facts are taken, no category or wall timer: the figures of a plain run.
"""
from __future__ import annotations

import atexit
import json
import os
import pathlib
import threading
import time

ENV = "EPG_TIMING_DIR"
#: ``0``: no CPU categories and no wall timers on the hot paths, only what costs nothing
#: (``epg bench mission`` times the walls with it, the split in a run of its own).
SPLIT_ENV = "EPG_TIMING_SPLIT"

_tls = threading.local()
_threads: list[dict] = []
_threads_lock = threading.Lock()
_walls: dict[str, list] = {}
_facts: dict = {}
_marks: dict = {}
_stages: dict[str, list] = {}
_process = {"name": None}


def enabled() -> bool:
    return bool(os.environ.get(ENV))


def split_enabled() -> bool:
    """The CPU categories and wall timers are installed (unless :data:`SPLIT_ENV` is ``0``)."""
    return os.environ.get(SPLIT_ENV, "1") != "0"


def _state():
    st = getattr(_tls, "st", None)
    if st is None:
        st = _tls.st = {"stack": [], "t0": 0, "cpu": {}, "calls": {}}
        with _threads_lock:
            _threads.append(st)
    return st


def timed(category: str, fn):
    """``fn`` with its thread CPU time charged to ``category`` (exclusive of nested timed calls)."""
    clock = time.thread_time_ns

    def wrapper(*args, **kwargs):
        st = _state()
        stack = st["stack"]
        cpu = st["cpu"]
        now = clock()
        if stack:
            top = stack[-1]
            cpu[top] = cpu.get(top, 0) + now - st["t0"]
        stack.append(category)
        st["calls"][category] = st["calls"].get(category, 0) + 1
        st["t0"] = now
        try:
            return fn(*args, **kwargs)
        finally:
            now = clock()
            top = stack.pop()
            cpu[top] = cpu.get(top, 0) + now - st["t0"]
            st["t0"] = now

    wrapper.__wrapped__ = fn
    wrapper.__name__ = getattr(fn, "__name__", "timed")
    return wrapper


def wall_timed(name: str, fn):
    """``fn`` with its wall time added to ``walls[name]`` (total seconds, calls)."""
    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            w = _walls.setdefault(name, [0.0, 0])
            w[0] += time.perf_counter() - t0
            w[1] += 1

    wrapper.__wrapped__ = fn
    return wrapper


def mark_first(name: str, fn):
    """Record the wall time and process CPU of the first call of ``fn`` (first grant)."""
    def wrapper(*args, **kwargs):
        if name not in _marks:
            t = os.times()
            _marks[name] = {"wall_unix": time.time(), "cpu_s": t.user + t.system}
        return fn(*args, **kwargs)

    wrapper.__wrapped__ = fn
    return wrapper


def _patch(owner, attr: str, wrap) -> None:
    setattr(owner, attr, wrap(getattr(owner, attr)))


def _cpu(category: str):
    return lambda fn: timed(category, fn)


def _component(cls, category: str) -> None:
    for attr in ("reset", "on_message", "update", "next_wakeup_ns", "precompute", "precompute_step"):
        if attr in cls.__dict__:
            _patch(cls, attr, _cpu(category))


def _codec() -> None:
    from interfaces import codec

    for attr in ("encode", "decode", "decode_frame"):
        _patch(codec, attr, _cpu("codec"))


def _bus() -> None:
    from interfaces.bus import InMemoryBus

    _patch(InMemoryBus, "publish", _cpu("transport"))


def _zenoh() -> None:
    from tools.runtime import processes
    from tools.runtime.zenoh_bus import ZenohBus

    _patch(ZenohBus, "publish", _cpu("transport"))
    orig_sub = ZenohBus.subscribe

    def subscribe(self, key_expr, callback):
        return orig_sub(self, key_expr, timed("transport", callback))

    ZenohBus.subscribe = subscribe
    orig_waiter = processes._make_waiter

    def make_waiter(*args, **kwargs):
        wait, check = orig_waiter(*args, **kwargs)
        return wall_timed("wait", wait), check

    processes._make_waiter = make_waiter


def _nodes(sim: bool, participant: bool, cpu: bool = True) -> None:
    from tools.runtime import node

    if sim:
        if cpu:
            _patch(node.SimNode, "grant", _cpu("node"))
            _patch(node.SimNode, "collect", _cpu("node"))
        _patch(node.SimNode, "grant", lambda fn: mark_first("first_grant", fn))
        _patch(node.SimNode, "finish", lambda fn: mark_first("run_end", fn))
        _patch(node.SimNode, "finish", _provisional_facts)
    if participant:
        if cpu:
            _patch(node.ParticipantNode, "handle_grant", _cpu("node"))
        _patch(node.ParticipantNode, "handle_grant", lambda fn: mark_first("first_grant", fn))


def _provisional_facts(fn):
    """The simulator's provisional grants (``tools.runtime.node.SimNode``) as facts at the run end."""
    def wrapper(self, *args, **kwargs):
        out = fn(self, *args, **kwargs)
        _facts["provisional_sent"] = self.provisional_sent
        _facts["provisional_taken"] = self.provisional_committed
        return out

    return wrapper


def _truth() -> None:
    from sim.truth import TruthSimulator

    _component(TruthSimulator, "truth")
    _patch(TruthSimulator, "update", lambda fn: wall_timed("truth.advance", fn))
    _patch(TruthSimulator, "precompute", lambda fn: wall_timed("truth.precompute", fn))
    _patch(TruthSimulator, "precompute_step", lambda fn: wall_timed("truth.precompute", fn))


def _recorder(first: bool, cpu: bool = True) -> None:
    from tools.runtime.recorder import Recorder

    # every frame's intake (checks, holding for its grant), its batches and the MCAP writing
    if cpu:
        _patch(Recorder, "_accept_frame", _cpu("recorder"))
        _patch(Recorder, "close", _cpu("recorder"))
    _patch(Recorder, "_accept_frame", _count_recorded)
    if first:
        _patch(Recorder, "on_payload", lambda fn: mark_first("first_grant", fn))


def _count_recorded(fn):
    """Count the messages the recorder takes (a frame's lines) as ``facts["recorded_messages"]``."""
    def wrapper(self, topic, frame):
        try:
            n = frame.count(b"\n") + 1
        except (AttributeError, TypeError):  # (junk that is not bytes: one message, refused)
            n = 1
        _facts["recorded_messages"] = _facts.get("recorded_messages", 0) + n
        return fn(self, topic, frame)

    wrapper.__wrapped__ = fn
    return wrapper


def stage_timed(name: str, fn):
    """``fn`` with its wall time and its process CPU *including waited-for children* (the forked
    plot and propagation workers, which the thread clock and ``cpu_s`` do not see) added to
    ``stages[name]``; nested stage calls are not subtracted (stages are meant not to nest)."""
    def wrapper(*args, **kwargs):
        t0, w0 = os.times(), time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            t1 = os.times()
            st = _stages.setdefault(name, [0.0, 0.0, 0.0, 0])
            st[0] += time.perf_counter() - w0
            st[1] += (t1.user + t1.system) - (t0.user + t0.system)
            st[2] += (t1.children_user + t1.children_system) - (t0.children_user + t0.children_system)
            st[3] += 1

    wrapper.__wrapped__ = fn
    return wrapper


#: The post-run stages of ``epg run`` (``stages`` in the report): what each wraps.
POST_RUN_STAGES = {
    "summary": (("tools.analysis.logdata", "load"), ("tools.analysis.summary", "dense_for"),
                ("tools.analysis.summary", "summarize")),
    "safety": (("tools.cli.commands.safety", "run_analysis"), ("tools.cli.commands.safety", "write_outputs")),
    "report": (("tools.analysis.report", "write_report"),),
}


def _post_run() -> None:
    import importlib

    from tools.cli.commands import run

    _patch(run, "post_run", _cpu("post-run"))
    _patch(run, "post_run", lambda fn: wall_timed("post-run", fn))
    _patch(run, "post_run", lambda fn: stage_timed("post-run", fn))
    for stage, targets in POST_RUN_STAGES.items():
        for module, attr in targets:  # post_run imports them at call time, so the module attribute is patched
            _patch(importlib.import_module(module), attr, lambda fn, st=stage: stage_timed(st, fn))


def _facts_of(fn):
    def wrapper(*args, **kwargs):
        facts = fn(*args, **kwargs)
        _facts.update({k: v for k, v in facts.items() if isinstance(v, (int, float, str))})
        if isinstance(facts.get("published"), dict):
            _facts["messages"] = sum(facts["published"].values())
        return facts

    return wrapper


def install(command: str, in_process: bool = False) -> None:
    """Wrap what the process of ``command`` runs; write the figures at exit. Without the
    split (:func:`split_enabled`), only the first-grant and run-end marks, the recorder's
    message count, the post-run stages and the facts."""
    name = {"record": "recorder"}.get(command, command)
    if command == "run":
        name = "in-process" if in_process else "run"
    _process["name"] = name
    cpu = split_enabled()
    if command in ("sim", "flight", "ground", "record"):
        if cpu:
            _codec()
            _zenoh()
        _nodes(sim=command == "sim", participant=command in ("flight", "ground"), cpu=cpu)
        if command == "sim":
            if cpu:
                from tools.runtime import work_ahead

                _truth()
                _patch(work_ahead.AheadOnThread, "_wait", lambda fn: wall_timed("truth.wait", fn))
        elif command == "record":
            _recorder(first=True, cpu=cpu)
        elif cpu:
            from tools.runtime import composition

            _component(composition.participant_class(command), command)
    elif command == "run":
        _post_run()
        if in_process:
            from tools.runtime import composition, inprocess, work_ahead

            _nodes(sim=True, participant=True, cpu=cpu)
            if cpu:
                _codec()
                _bus()
                _truth()
                _patch(work_ahead.AheadOnThread, "_wait", lambda fn: wall_timed("truth.wait", fn))
                _recorder(first=False)
                for p in composition.PARTICIPANTS:
                    _component(composition.participant_class(p), p)
            _patch(inprocess, "run_in_process", _facts_of)
        else:
            from tools.runtime import orchestrator

            _patch(orchestrator, "run_processes", _facts_of)
    atexit.register(_dump)


def _process_start_unix() -> float | None:
    """Creation time of this process (Linux /proc; None elsewhere)."""
    try:
        stat = pathlib.Path("/proc/self/stat").read_text()
        start_ticks = int(stat.rsplit(")", 1)[1].split()[19])
        btime = next(int(line.split()[1]) for line in pathlib.Path("/proc/stat").read_text().splitlines()
                     if line.startswith("btime"))
        return btime + start_ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, StopIteration):
        return None


def report() -> dict:
    """This process's figures so far."""
    t = os.times()
    cpu: dict[str, float] = {}
    calls: dict[str, int] = {}
    with _threads_lock:
        for st in _threads:
            for k, v in st["cpu"].items():
                cpu[k] = cpu.get(k, 0) + v
            for k, v in st["calls"].items():
                calls[k] = calls.get(k, 0) + v
    out = {
        "process": _process["name"], "pid": os.getpid(),
        "cpu_s": round(t.user + t.system, 3), "user_s": round(t.user, 3), "system_s": round(t.system, 3),
        "categories": {k: {"cpu_s": round(v / 1e9, 3), "calls": calls.get(k, 0)} for k, v in sorted(cpu.items())},
        "walls": {k: {"wall_s": round(w, 3), "calls": n} for k, (w, n) in sorted(_walls.items())},
        "stages": {k: {"wall_s": round(w, 3), "cpu_s": round(c, 3), "children_cpu_s": round(ch, 3), "calls": n}
                   for k, (w, c, ch, n) in _stages.items()},
        "facts": dict(_facts),
    }
    start = _process_start_unix()
    first = _marks.get("first_grant")
    end = _marks.get("run_end")
    if first and end:
        out["loop_wall_s"] = round(end["wall_unix"] - first["wall_unix"], 3)
        out["loop_cpu_s"] = round(end["cpu_s"] - first["cpu_s"], 3)
    if first:
        out["startup_cpu_s"] = round(first["cpu_s"], 3)
        if start is not None:
            out["first_grant_s"] = round(first["wall_unix"] - start, 3)
    return out


def _dump() -> None:
    folder = os.environ.get(ENV)
    if not folder or not _process["name"]:
        return
    path = pathlib.Path(folder)
    path.mkdir(parents=True, exist_ok=True)
    (path / f"{_process['name']}.json").write_text(json.dumps(report(), indent=1) + "\n")
