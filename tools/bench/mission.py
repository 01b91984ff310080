"""Mission benchmark: the default scenario over zenoh and in-process, and where the time goes.

Runs ``epg run --in-process`` and ``epg run`` (four processes over zenoh) as child
commands with ``EPG_TIMING_DIR`` set (``tools/runtime/timing.py``), so every process
writes its CPU time per category at exit. Prints per mode: the loop's wall (first grant
to last), the whole command's wall (start-up, loop, summary and report), messages per
wall second of the loop, the grants (the same in both modes), CPU seconds per process and
the split (truth, flight, ground, codec, transport, recorder, node, post-run and its forked
workers, the rest), the post-run's parts (summary, report and, with ``--safety``, the
thrust-loss analysis: wall and CPU, forked workers included), the first-grant latency of each
process, and the lockstep overlap (how much of the truth's integration runs ahead, while
flight and ground work, and how long the simulator waits for them).

The walls, messages/s and CPU per process come from plain runs (``EPG_TIMING_SPLIT=0``: only
the first-grant and run-end marks, no timer on the hot paths): the figures a user's
``epg run`` gives. The CPU split, the timers' overhead and the overlap come from one more run
of each mode with the timers, whose loop (printed too) is slower by their cost. A short
warm-up run comes first (numba caches, font cache: what only a checkout's first run pays).
On a shared machine the walls vary with the load: ``--repeat N`` makes N plain runs of each mode,
interleaved (in-process, zenoh, in-process, ...), and keeps the fastest of each; the ratio is
given both ways, of the two fastest and per back-to-back pair (with the pairs' median), and
the load average is printed beside the figures. The zenoh loop's wall beyond the in-process
loop per grant is what a lockstep round over zenoh costs on top of the same work; the zenoh
run also prints its provisional grants sent and taken and so its round trips (the time
protocol's, ``tools.runtime.node.SimNode``: a grant taken provisionally needs none of its own).
"""
from __future__ import annotations

import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

from tools.bench import BenchFailed

NAME = "mission"
HELP = ("default scenario over zenoh and in-process: loop and whole-command wall, ratio, messages/s, "
        "CPU per process and its split (truth, flight, ground, codec, transport, recorder, post-run)")

#: Run order within a repeat: each in-process run is followed at once by its zenoh run.
MODES = ("in-process", "zenoh")
CATEGORIES = ("truth", "flight", "ground", "codec", "transport", "recorder", "node", "post-run")
#: The post-run's parts (``tools.runtime.timing.POST_RUN_STAGES``); ``safety`` with ``--safety`` only.
POST_RUN_PARTS = ("summary", "report", "safety")


def _run_once(mode: str, days: float | None, tmp: pathlib.Path, k: int, safety: bool = False,
              split: bool = True) -> dict:
    """One ``epg run`` of ``mode``; ``split``: with the CPU categories and wall timers."""
    from tools.cli.runargs import free_port
    from tools.runtime import timing

    out = tmp / f"{mode}-{k}{'-split' if split else ''}"
    timing_dir = out / "timing"
    cmd = [sys.executable, "-m", "tools.cli", "run", "--out", str(out), "--quiet"]
    if days is not None:
        cmd += ["--days", repr(float(days))]
    if safety:
        cmd.append("--safety")
    if mode == "in-process":
        cmd.append("--in-process")
    else:
        cmd += ["--port", str(free_port())]
    env = dict(os.environ, **{timing.ENV: str(timing_dir), timing.SPLIT_ENV: "1" if split else "0"})
    load0 = os.getloadavg()[0]
    whole = _child(cmd, f"the {mode} run", env)
    procs = {p.stem: json.loads(p.read_text()) for p in sorted(timing_dir.glob("*.json"))}
    return {"whole_s": whole, "procs": procs, "load": (load0 + os.getloadavg()[0]) / 2}


def _warm_up(tmp: pathlib.Path) -> float:
    """One short in-process run with its report before the measured ones, so that none of
    them pays for what only the first run of a checkout does (numba compiling its kernels,
    ~18 s; matplotlib building its font cache): on a fresh clone the first pair's ratio was
    0.53. A few seconds when everything is cached. Returns its wall (s)."""
    cmd = [sys.executable, "-m", "tools.cli", "run", "--in-process", "--days", "1", "--quiet",
           "--out", str(tmp / "warm-up")]
    return _child(cmd, "the warm-up run")


def _child(cmd: list[str], what: str, env: dict | None = None) -> float:
    """Run the child command ``cmd``; its wall (s). A failure raises :class:`BenchFailed` in one
    line naming ``what`` and quoting the child's own last line (its one-line error)."""
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise BenchFailed(f"{what} ({' '.join(cmd[2:])}) failed with exit code {proc.returncode}: {last}")
    return wall


def _loop_s(mode: str, r: dict) -> float:
    """First grant to the run end, by the simulator's clock."""
    return r["procs"]["in-process" if mode == "in-process" else "sim"]["loop_wall_s"]


def _grants(mode: str, r: dict) -> int:
    """The run's grants (lockstep steps), as the process that ran the loop counted them."""
    return int(r["procs"].get("in-process" if mode == "in-process" else "run", {}).get("facts", {}).get("steps", 0))


def per_grant_beyond_ms(in_process_loop_s: float, zenoh_loop_s: float, grants: int) -> float | None:
    """The zenoh loop's wall beyond the in-process loop, per grant (ms): what one round of the
    lockstep (the simulator's grant to each participant it names, their answers back) costs over
    zenoh on top of the same work in one process. None without grants."""
    return round(1e3 * (zenoh_loop_s - in_process_loop_s) / grants, 3) if grants > 0 else None


def _messages(mode: str, r: dict) -> int:
    if mode == "in-process":
        return int(r["procs"]["in-process"]["facts"].get("messages", 0))
    return int(r["procs"].get("recorder", {}).get("facts", {}).get("recorded_messages", 0))  # the frames' lines


def pair_ratios(in_process_s: list[float], zenoh_s: list[float]) -> list[float]:
    """zenoh ÷ in-process loop of each back-to-back pair (run k of each mode).

    This machine's speed drifts by 10-40 % within an hour, so the ratio of the two best loops
    can pair a fast minute with a slow one; a pair's two runs share their minute."""
    return [z / i for i, z in zip(in_process_s, zenoh_s) if i > 0]


def _clock_read_s() -> float:
    """Cost of one thread-CPU clock read here and now (two per timed call)."""
    n = 20000
    t0 = time.perf_counter()
    for _ in range(n):
        time.thread_time_ns()
    return (time.perf_counter() - t0) / n


def split(procs: dict) -> dict[str, float]:
    """CPU seconds per category over all processes; ``rest`` = process CPU not in any category;
    ``post-run, forked workers``: the post-run's plot and propagation workers (outside every
    process's own CPU, so added to the total)."""
    out = {c: 0.0 for c in CATEGORIES}
    total = 0.0
    for p in procs.values():
        total += p["cpu_s"]
        for c, v in p["categories"].items():
            out[c] = out.get(c, 0.0) + v["cpu_s"]
    out["rest (start-up, zenoh threads, interpreter)"] = total - sum(out.values())
    workers = sum(p.get("stages", {}).get("post-run", {}).get("children_cpu_s", 0.0) for p in procs.values())
    out["post-run, forked workers"] = workers
    out["total"] = total + workers
    return out


def _figures(mode: str, r: dict, timed: dict) -> dict:
    """Walls and CPU per process from the plain run ``r``; the split, the timers' overhead and
    the overlap from the timed run ``timed``."""
    loop = _loop_s(mode, r)
    msgs = _messages(mode, r)
    f = {
        "loop wall (first grant to last) s": round(loop, 2),
        "whole command wall s": round(r["whole_s"], 2),
        "messages": msgs,
        "messages per loop wall s": round(msgs / loop) if loop > 0 else None,
        "grants": _grants(mode, r),
        "load average during the run": round(r["load"], 1),
    }
    sim_facts = r["procs"].get("sim", {}).get("facts", {})
    if "provisional_taken" in sim_facts:   # (zenoh: the time protocol's provisional grants, tools.runtime.node)
        taken = int(sim_facts["provisional_taken"])
        f["provisional grants sent / taken"] = f"{int(sim_facts.get('provisional_sent', 0))} / {taken}"
        f["round trips (grants less the provisional ones taken)"] = f["grants"] - taken
    for name, p in r["procs"].items():
        extra = ""
        if "first_grant_s" in p:
            extra = f", first grant {p['first_grant_s']:.2f} s after start ({p['startup_cpu_s']:.2f} s CPU)"
        f[f"CPU s, {name}"] = f"{p['cpu_s']:.2f}{extra}"
    f["timed run (for the split): loop wall s / CPU s"] = (
        f"{_loop_s(mode, timed):.2f} / {sum(p['cpu_s'] for p in timed['procs'].values()):.2f}")
    for c, v in split(timed["procs"]).items():
        f[f"split CPU s, {c}"] = round(v, 2)
    calls = sum(c["calls"] for p in timed["procs"].values() for c in p["categories"].values())
    f["timer overhead (estimate, in the split's CPU) s"] = round(calls * 2 * _clock_read_s(), 2)
    main = r["procs"].get("run" if mode != "in-process" else "in-process", {})
    stages = main.get("stages", {})
    if "post-run" in stages:
        for name in ("post-run", *POST_RUN_PARTS):
            if name in stages:
                st = stages[name]
                f[f"{name} wall s / CPU s (of which forked workers)"] = (
                    f"{st['wall_s']:.2f} / {st['cpu_s'] + st['children_cpu_s']:.2f} ({st['children_cpu_s']:.2f})")
    elif "post-run" in main.get("walls", {}):
        f["post-run wall s"] = main["walls"]["post-run"]["wall_s"]
    sim = timed["procs"].get("sim" if mode != "in-process" else "in-process", {}).get("walls", {})
    if "truth.precompute" in sim:
        pre = sim["truth.precompute"]["wall_s"]
        adv = sim.get("truth.advance", {}).get("wall_s", 0.0)
        f["truth wall s integrated ahead (precompute) / on demand (update)"] = f"{pre:.2f} / {adv:.2f}"
        if "wait" in sim:
            f["sim wall s waiting for flight+ground (overlap left)"] = round(sim["wait"]["wall_s"], 2)
        if "truth.wait" in sim:
            f["main thread wall s waiting for the truth's work-ahead thread (overlap left)"] = round(
                sim["truth.wait"]["wall_s"], 2)
    return f


_LOOP = "import time\nt = time.perf_counter()\ns = 0\nfor i in range({n}): s += i\nprint(time.perf_counter() - t)"


def host_loop_s(n: int = 10**7, at_once: int = 1) -> float:
    """Wall seconds of a bare Python loop of ``n`` additions, ``at_once`` copies in separate
    processes at the same time (the slowest): how fast this host is right now, one core and
    all. On one 2-core machine kind a loop alone took 0.5 to 3.1 s on different hours and
    hosts, and two at once 0.66 and 1.19 s where one alone took 0.66: the second core is not
    always all there, and the zenoh run needs it most. Printed beside the figures so that
    benches of different hours compare."""
    procs = [subprocess.Popen([sys.executable, "-c", _LOOP.format(n=int(n))], stdout=subprocess.PIPE, text=True)
             for _ in range(at_once)]
    outs = [p.communicate()[0] for p in procs]
    try:
        return max(float(o) for o in outs)
    except ValueError:
        return float("nan")


def _host_speed() -> str:
    return f"{host_loop_s():.2f} alone, {host_loop_s(at_once=os.cpu_count() or 1):.2f} with one per core"


def run(args) -> dict:
    days = getattr(args, "days", None)
    repeat = max(1, int(getattr(args, "repeat", None) or 1))
    safety = bool(getattr(args, "safety", False))
    results: dict[str, dict] = {}
    timed: dict[str, dict] = {}
    runs: dict[str, list[dict]] = {mode: [] for mode in MODES}
    with tempfile.TemporaryDirectory(prefix="epg-bench-mission-") as tmp:
        warm_s = _warm_up(pathlib.Path(tmp))
        host_before = _host_speed()
        for k in range(repeat):   # interleaved: a pair is measured at the same machine speed
            for mode in MODES:
                runs[mode].append(_run_once(mode, days, pathlib.Path(tmp), k, safety, split=False))
        for mode in MODES:
            results[mode] = min(runs[mode], key=lambda r: _loop_s(mode, r))
            timed[mode] = _run_once(mode, days, pathlib.Path(tmp), repeat, safety, split=True)
        host_after = _host_speed()
    fig = {"scenario": f"ep_gemini{'' if days is None else f', first {days:g} days'}, best of {repeat}"
                       f"{', with the thrust-loss analysis' if safety else ''}",
           "cores": os.cpu_count(),
           "host speed: a Python loop of 10^7 additions, s, before the runs": host_before,
           "host speed: the same, after the runs": host_after,
           "warm-up run (1 day in-process with its report: numba caches, fonts; not measured) wall s":
               round(warm_s, 2)}
    for mode, r in results.items():
        for k, v in _figures(mode, r, timed[mode]).items():
            fig[f"{mode}: {k}"] = v
    li, lz = _loop_s("in-process", results["in-process"]), _loop_s("zenoh", results["zenoh"])
    fig["zenoh / in-process loop ratio"] = round(lz / li, 2) if li > 0 else None
    pairs = pair_ratios([_loop_s("in-process", r) for r in runs["in-process"]],
                        [_loop_s("zenoh", r) for r in runs["zenoh"]])
    fig["zenoh / in-process loop ratio of each pair (run k of each mode, back to back)"] = (
        ", ".join(f"{x:.2f}" for x in pairs))
    fig["zenoh / in-process loop ratio, median of the pairs"] = round(statistics.median(pairs), 2) if pairs else None
    fig["zenoh loop wall beyond the in-process loop, per grant ms"] = per_grant_beyond_ms(
        li, lz, _grants("zenoh", results["zenoh"]))
    fig["zenoh / in-process whole-command ratio"] = round(results["zenoh"]["whole_s"] / results["in-process"]["whole_s"], 2)
    return fig
