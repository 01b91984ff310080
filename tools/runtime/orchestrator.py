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
#: Wall seconds the simulator may take to exit once the run has ended (its RunEnd was seen).
SIM_EXIT_AFTER_END_S = 60.0
#: The monitor's zenoh open is tried in slices this long (wall seconds), see :class:`_Monitor`.
MONITOR_CONNECT_SLICE_S = 1.0
STOP_ORDER = ("sim", "flight", "ground", "recorder")
STOP_GRACE_S = 20.0
#: The progress display looks at the newest grant this often (wall seconds), before the first
#: grant FIRST_GRANT_POLL_S (the loop's wall time starts there).
POLL_S = 0.05
FIRST_GRANT_POLL_S = 0.005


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


class _StallNotes:
    """The simulator's stall reports (``stalled:`` lines of ``sim.stderr.log``), shown as they
    come (above the progress bar, or as plain lines): a run stalled by a cold numba cache or
    a slow subscriber says so while the user waits, not only once it is over."""

    def __init__(self, path: pathlib.Path, bar: ProgressBar | None) -> None:
        self.path, self.bar = path, bar
        self.offset, self.partial = 0, ""

    def poll(self) -> None:
        try:
            with open(self.path, "rb") as f:
                f.seek(self.offset)
                chunk = f.read()
        except OSError:
            return
        self.offset += len(chunk)
        *lines, self.partial = (self.partial + chunk.decode(errors="replace")).split("\n")
        for line in lines:
            if "stalled:" in line:
                text = f"epg run: note: {line.strip()}"
                if self.bar:
                    self.bar.note(text)
                else:
                    print(text, file=sys.stderr, flush=True)


class _Monitor:
    """The progress monitor's zenoh client, opened in a thread of its own.

    A client's open blocks until it reaches the router (the simulator); on a busy machine
    a short run can end, and its router leave, before that, and a blocking open would hang
    ``epg run`` after every process has exited. So the thread tries in short slices
    (:data:`MONITOR_CONNECT_SLICE_S`) until it is connected or closed, and closing joins it:
    no thread is ever left inside zenoh's open at interpreter exit (that aborted the
    process: "FATAL: exception not rethrown", exit -6, after a finished run)."""

    def __init__(self, bus_cls, port: int, creds=None) -> None:
        self._lock = threading.Lock()
        self._subs: list = []
        self._polls: dict = {}
        self._bus = None
        self._closed = threading.Event()
        self._thread = threading.Thread(target=self._open, args=(bus_cls, port, creds), name="monitor-open",
                                        daemon=True)
        self._thread.start()

    def _open(self, bus_cls, port: int, creds) -> None:
        from tools.runtime.zenoh_bus import BusRefused

        while not self._closed.is_set():
            try:
                bus = bus_cls("monitor", "client", port, creds, connect_timeout_s=MONITOR_CONNECT_SLICE_S,
                              bundles="watch")  # the clock and the run end only
            except BusRefused:
                continue  # the router is not up yet (or gone): try again unless closed
            with self._lock:
                if self._closed.is_set():
                    bus.close()
                    return
                for key, cb in self._subs:
                    bus.subscribe(key, cb)
                self._bus = bus
            return

    def subscribe(self, key_expr: str, callback) -> None:
        with self._lock:
            self._subs.append((key_expr, callback))
            if self._bus is not None:
                self._bus.subscribe(key_expr, callback)

    def latest(self, key_expr: str):
        """(topic, payload) of the newest sample on ``key_expr`` since the last call, or None
        (``ZenohBus.latest``: for the display; none before the session is open)."""
        with self._lock:
            if self._bus is None:
                return None
            poll = self._polls.get(key_expr)
            if poll is None:
                poll = self._polls[key_expr] = self._bus.latest(key_expr)
        return poll()

    def __enter__(self) -> "_Monitor":
        return self

    def __exit__(self, *exc) -> None:
        with self._lock:
            self._closed.set()
            bus, self._bus = self._bus, None
        if bus is not None:
            bus.close()
        self._thread.join(4 * MONITOR_CONNECT_SLICE_S + 5.0)


def run_processes(scenario_arg: str, scenario, out_dir: pathlib.Path, port: int, days, seed,
                  command_line: list[str], show_progress: bool = True, timeout_s: float | None = None) -> dict:
    """Run the four processes; return facts (wall time, exit codes). Raises RuntimeError on failure
    (:class:`Interrupted` on SIGINT/SIGTERM, after every child was stopped in order)."""
    from tools.runtime.zenoh_bus import check_env

    check_env()
    out_dir.mkdir(parents=True, exist_ok=True)
    up = scenario.config.ground.uplink
    from interfaces.keys import load_uplink_key

    load_uplink_key(env_var=up.key_env, key_file=up.key_file)  # create the default key once, not racing
    creds_dir = out_dir / "credentials"
    from tools.runtime import credentials

    (creds_dir / credentials.USERS_FILE).unlink(missing_ok=True)  # a previous run's, in the same folder
    creds = credentials.create(creds_dir)  # fresh passwords per run; children get the path
    common = [scenario_arg, "--port", str(port), "--credentials", str(creds_dir)]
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
    notes = _StallNotes(out_dir / "sim.stderr.log", bar)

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
        with _Monitor(ZenohBus, port, creds) as mon:
            lock = threading.Lock()

            def take_clock(now: float) -> None:
                # The newest grant since the last look (polled: the progress needs no callback
                # per grant, see ZenohBus.latest); its wall time is that of the look, <= POLL_S late.
                got_clock = mon.latest(topics.CLOCK)
                if got_clock is None:
                    return
                try:
                    g = codec.decode(*got_clock)[0]
                except ValueError:
                    return  # not a grant (junk on the bus): progress display only
                with lock:
                    state.setdefault("first_grant_wall", now)  # display and benchmark only
                    if "run_end_wall" not in state:  # (the run end has the last word)
                        state["t_ns"], state["steps"] = g.t_ns, g.step + 1
                        state["last_grant_wall"] = now

            def on_run_end(topic: str, payload: bytes) -> None:
                now = time.monotonic()
                try:
                    end = codec.decode(topic, payload)[0]
                except ValueError:
                    return  # junk on the bus: progress display only
                with lock:
                    state["run_end_wall"] = now
                    state["t_ns"], state["steps"] = end.t_ns, end.steps
                    if end.status == "aborted":
                        state["aborted"] = str(end.reason)[:500]
                    if "first_grant_wall" in state:
                        state["last_grant_wall"] = now

            mon.subscribe(topics.RUN_END, on_run_end)
            while True:
                if got:
                    failure = f"interrupted by {got[0]}"
                    break
                codes = {n: p.poll() for n, p in procs.items()}
                bad = [n for n, c in codes.items() if c not in (None, 0)]
                if bad:
                    # The cause first: a process killed by a signal, before those that exited with
                    # an error because it was gone (they can end within one poll of it, under load).
                    first = min(bad, key=lambda n: (codes[n] >= 0, ORDER.index(n)))
                    failure = f"the {first} process failed ({_describe_exit(codes[first])})"
                    with lock:
                        aborted = state.get("aborted")
                    if aborted and codes[first] >= 0:   # the simulator said why: that is the cause
                        failure = f"the simulator aborted the run: {aborted}; {failure}"
                    break
                if all(c == 0 for c in codes.values()):
                    break
                early = [n for n, c in codes.items() if c == 0 and n in ("flight", "ground", "recorder")
                         and codes["sim"] is None]
                if early and time.monotonic() - wall0 > 1 and codes["sim"] is None:
                    # A participant that ends before the simulator did not see a completed run;
                    # after the RunEnd, the simulator still waits for the recorder and closes
                    # its session (seconds on a loaded machine): give it time.
                    grace, ended = 1.0, False
                    deadline = time.monotonic() + grace
                    while procs["sim"].poll() is None and time.monotonic() < deadline and not got:
                        with lock:
                            ended = "run_end_wall" in state
                        if ended and grace < SIM_EXIT_AFTER_END_S:
                            grace = SIM_EXIT_AFTER_END_S
                            deadline = time.monotonic() + grace
                        time.sleep(0.05)
                    if procs["sim"].poll() is None:
                        failure = (f"the sim process did not exit {grace:.0f} s after the end of the run" if ended
                                   else f"the {early[0]} process exited before the end of the run")
                        break
                    continue
                if timeout_s is not None and time.monotonic() - wall0 > timeout_s:
                    failure = f"timed out after {timeout_s:.0f} s"
                    break
                take_clock(time.monotonic())
                if bar:
                    with lock:
                        bar.update((state["t_ns"] - scenario.epoch_ns) / 86400e9, state["steps"])
                notes.poll()
                # Look often until the run starts (the first grant's wall time), then 20 times a second.
                time.sleep(POLL_S if "first_grant_wall" in state else FIRST_GRANT_POLL_S)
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
    notes.bar = None
    notes.poll()   # stalls the simulator reported after the last look (the others were shown as they came)
    loop = state.get("last_grant_wall", 0.0) - state.get("first_grant_wall", 0.0)
    return {"wall_s": wall, "loop_wall_s": loop, "steps": state["steps"],
            "exit_codes": {n: p.returncode for n, p in procs.items()}}
