"""`epg run`: start sim, flight, ground and the recorder as separate OS processes, watch them.

The orchestrator shows progress from the simulator's clock (a zenoh client of its own,
subscribing to ``epg/sim/clock``), waits for the end, and stops everything with a message
naming the process as soon as one of them dies.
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
    try:
        for name in ORDER:
            procs[name] = subprocess.Popen(cmds[name], stdout=logs[name], stderr=subprocess.STDOUT, env=env)
        with ZenohBus("monitor", "client", port) as mon:
            lock = threading.Lock()

            def on_clock(topic: str, payload: bytes) -> None:
                g = codec.decode(topic, payload)[0]
                with lock:
                    state["t_ns"], state["steps"] = g.t_ns, g.step + 1
                    now = time.monotonic()  # display and benchmark only
                    state.setdefault("first_grant_wall", now)
                    state["last_grant_wall"] = now

            mon.subscribe(topics.CLOCK, on_clock)
            while True:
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
                    # A participant exits 0 only after a completed RunEnd; the simulator follows once
                    # the recorder has left (seconds on a loaded machine). One that never does is a failure.
                    try:
                        procs["sim"].wait(30.0)
                    except subprocess.TimeoutExpired:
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
        if failure:
            for p in procs.values():
                if p.poll() is None:
                    p.terminate()
            for p in procs.values():
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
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
        raise RuntimeError(f"{failure}; stopped the others. Process output: {detail}")
    loop = state.get("last_grant_wall", 0.0) - state.get("first_grant_wall", 0.0)
    return {"wall_s": wall, "loop_wall_s": loop, "steps": state["steps"],
            "exit_codes": {n: p.returncode for n, p in procs.items()}}
