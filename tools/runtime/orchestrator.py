"""`epg run`: start sim, flight, ground and the recorder as separate OS processes, watch them.

The orchestrator shows progress from the simulator's clock (a zenoh client of its own,
subscribing to ``epg/sim/clock``), waits for the end, and stops everything with a message
naming the process as soon as one of them dies.

Stopping (a child died, SIGINT/Ctrl-C or SIGTERM to ``epg run``, a time-out) goes in order,
so the log is always finished: the simulator first (on SIGTERM it collects the answers to
its last grant and publishes a RunEnd "interrupted"; flight and ground then end by
themselves), then flight and ground, and the recorder last, which writes what it holds, the
count check and the MCAP summary. A process that does not end within :data:`STOP_GRACE_S`
of its signal is killed. The children run in their own session, so a Ctrl-C in the terminal
reaches ``epg run`` alone and the order holds.
"""
from __future__ import annotations

import json
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time

from interfaces import codec, topics
from tools.cli.progress import ProgressBar

ORDER = ("recorder", "flight", "ground", "sim")
STOP_ORDER = ("sim", "flight", "ground", "recorder")
STOP_GRACE_S = 20.0


class Interrupted(RuntimeError):
    """``epg run`` got SIGINT or SIGTERM; its children were stopped in order."""

    def __init__(self, text: str, signame: str) -> None:
        super().__init__(text)
        self.signame = signame


def stop_in_order(procs: dict[str, subprocess.Popen], grace_s: float = STOP_GRACE_S) -> dict[str, str]:
    """Stop the children in :data:`STOP_ORDER`; returns how each one ended.

    The simulator gets SIGTERM at once; each other one is first given a few seconds to end by
    itself (on the RunEnd the simulator sent), then SIGTERM; whoever has not ended ``grace_s``
    after its SIGTERM is killed.
    """
    how = {}
    for name in STOP_ORDER:
        p = procs.get(name)
        if p is None:
            continue
        if p.poll() is not None:
            how[name] = "had ended"
            continue
        if name == "sim":
            p.terminate()
            sent = True
        else:
            sent = False
            try:  # flight and ground end at the RunEnd at once; the recorder, last, then has
                # nobody left to hear from, and on SIGTERM writes all it holds and finishes the file
                p.wait(min(grace_s, 5.0 if name != "recorder" else 2.0))
            except subprocess.TimeoutExpired:
                p.terminate()
                sent = True
        try:
            p.wait(grace_s)
            how[name] = "stopped (SIGTERM)" if sent else "ended by itself"
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
            how[name] = "killed (did not stop)"
    return how


def _describe_exit(code: int) -> str:
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


def run_processes(scenario_arg: str, scenario, out_dir: pathlib.Path, port: int, days, seed,
                  command_line: list[str], show_progress: bool = True, timeout_s: float | None = None) -> dict:
    """Run the four processes; return facts (wall time, exit codes). Raises RuntimeError on failure."""
    from tools.errors import InputError
    from tools.runtime.zenoh_bus import block_wait_before_close_us

    try:
        block_wait_before_close_us()
    except ValueError as exc:
        raise InputError(str(exc)) from None
    out_dir.mkdir(parents=True, exist_ok=True)
    up = scenario.data["ground"]["uplink"]
    from interfaces.keys import load_uplink_key

    load_uplink_key(env_var=up["key_env"], key_file=up.get("key_file"))  # create the default key once, not racing
    common = [scenario_arg, "--port", str(port)]
    if days is not None:
        common += ["--days", repr(float(days))]
    if seed is not None:
        common += ["--seed", str(seed)]
    exe = [sys.executable, "-m", "tools.cli"]
    cmds = {
        "recorder": exe + ["record", *common, "--out", str(out_dir / "log.mcap"), "--cmdline", json.dumps(command_line)],
        "flight": exe + ["flight", *common],
        "ground": exe + ["ground", *common],
        "sim": exe + ["sim", *common],
    }
    env = dict(os.environ)
    env.setdefault("PYTHONUNBUFFERED", "1")
    total_days = (scenario.end_ns - scenario.epoch_ns) / 86400e9
    bar = ProgressBar(total_days, "epg run") if show_progress else None
    state = {"t_ns": scenario.epoch_ns, "steps": 0}

    from tools.runtime.zenoh_bus import ZenohBus

    procs: dict[str, subprocess.Popen] = {}
    wall0 = time.monotonic()
    logs = {name: open(out_dir / f"{name}.stderr.log", "w+") for name in ORDER}
    failure = None
    got: list[str] = []

    def on_signal(signum, frame) -> None:
        got.append(signal.Signals(signum).name)

    old_handlers = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        for name in ORDER:
            procs[name] = subprocess.Popen(cmds[name], stdout=logs[name], stderr=subprocess.STDOUT, env=env,
                                           start_new_session=True)
        with ZenohBus("monitor", "client", port) as mon:
            lock = threading.Lock()

            def on_clock(topic: str, payload: bytes) -> None:
                try:
                    g = codec.decode(topic, payload)[0]
                except ValueError:
                    return  # not a grant (junk on the bus): progress display only
                with lock:
                    state["t_ns"], state["steps"] = g.t_ns, g.step + 1
                    now = time.monotonic()  # display and benchmark only
                    state.setdefault("first_grant_wall", now)
                    state["last_grant_wall"] = now

            mon.subscribe(topics.CLOCK, on_clock)
            while True:
                if got:
                    failure = f"interrupted by {got[0]}"
                    break
                codes = {n: p.poll() for n, p in procs.items()}
                bad = [n for n, c in codes.items() if c not in (None, 0)]
                if bad:
                    first = min(bad, key=lambda n: ORDER.index(n))
                    failure = f"the {first} process failed ({_describe_exit(codes[first])})"
                    break
                if all(c == 0 for c in codes.values()):
                    break
                early = [n for n, c in codes.items() if c == 0 and n in ("flight", "ground", "recorder")
                         and codes["sim"] is None]
                if early and time.monotonic() - wall0 > 1 and codes["sim"] is None:
                    # Exit 0 means it saw the RunEnd "completed"; the simulator then waits for the
                    # recorder to finish its file. Still there long after: something is wrong.
                    first_early = state.setdefault("first_early_wall", time.monotonic())
                    if time.monotonic() - first_early > STOP_GRACE_S + 60:
                        failure = f"the {early[0]} process exited before the end of the run"
                        break
                if timeout_s is not None and time.monotonic() - wall0 > timeout_s:
                    failure = f"timed out after {timeout_s:.0f} s"
                    break
                if bar:
                    with lock:
                        bar.update((state["t_ns"] - scenario.epoch_ns) / 86400e9, state["steps"])
                time.sleep(0.05)
    finally:
        stopped = {}
        if failure or any(p.poll() is None for p in procs.values()):
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not cut the ordered stop
            stopped = stop_in_order(procs)
        for s, h in old_handlers.items():
            signal.signal(s, h)
        if bar:
            bar.close()
        for f in logs.values():
            f.close()
    wall = time.monotonic() - wall0
    tails = {}
    for name in ORDER:
        text = (out_dir / f"{name}.stderr.log").read_text(errors="replace").strip()
        if text:
            tails[name] = text.splitlines()[-5:]
    if failure:
        detail = "; ".join(f"{n}: {' | '.join(t)}" for n, t in tails.items())
        order = ", ".join(f"{n} {h}" for n, h in stopped.items())
        text = f"{failure}; stopped in order: {order}. Process output: {detail}"
        if got:
            raise Interrupted(text, got[0])
        raise RuntimeError(text)
    for line in tails.get("sim", []):  # stalls the simulator reported (a slow subscriber)
        if "stalled:" in line:
            print(f"epg run: note: {line}", file=sys.stderr)
    loop = state.get("last_grant_wall", 0.0) - state.get("first_grant_wall", 0.0)
    return {"wall_s": wall, "loop_wall_s": loop, "steps": state["steps"],
            "exit_codes": {n: p.returncode for n, p in procs.items()}}
