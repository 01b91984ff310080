"""Process main loops: one component (or the recorder) per OS process, over zenoh.

Each loop owns exactly one zenoh session (context-managed: an unclosed session hangs the
interpreter at exit). Wall-clock time appears here only as timeouts and liveness checks,
never in any component's logic.
"""
from __future__ import annotations

import signal
import sys
import threading
import time

from interfaces import topics
from interfaces.scenario import Scenario
from tools.runtime import composition
from tools.runtime.node import ParticipantNode, ProtocolError, SimNode
from tools.runtime.recorder import Recorder, describe_mismatch
from tools.runtime.zenoh_bus import ZenohBus

REQUIRED = ("flight", "ground", "recorder")
STARTUP_TIMEOUT_S = 120.0
STEP_TIMEOUT_S = 300.0
RUN_END_STRAGGLER_S = 10.0  # how long the recorder waits for messages the RunEnd counts
RECORDER_QUEUE_REPORT = 100_000  # messages waiting for the MCAP writer before the recorder says so


class PeerDied(RuntimeError):
    pass


class StopSignal:
    """SIGTERM / SIGINT only set a flag, which the loops check between steps: a signal never
    cuts a message, a grant or the log file in half (``epg run`` stops its children in order)."""

    def __init__(self) -> None:
        self.name: str | None = None
        for s in (signal.SIGTERM, signal.SIGINT):
            signal.signal(s, self._on)

    def _on(self, signum, frame) -> None:
        self.name = signal.Signals(signum).name

    def __bool__(self) -> bool:
        return self.name is not None


def _wait_alive(bus: ZenohBus, names: set[str], timeout_s: float, stop: StopSignal) -> set[str]:
    """``bus.wait_alive`` in short slices, so a stop signal ends the wait at once."""
    deadline = time.monotonic() + timeout_s
    missing = set(names)
    while missing and not stop and time.monotonic() < deadline:
        missing = bus.wait_alive(names, min(0.25, max(0.0, deadline - time.monotonic())))
    return missing


def _say(name: str, text: str) -> None:
    print(f"epg {name}: {text}", file=sys.stderr, flush=True)


def _make_waiter(inbox, bus: ZenohBus, watch: tuple[str, ...], timeout_s: float):
    cv = inbox.lock

    def check() -> None:
        gone = [n for n in watch if n not in bus.alive()]
        if gone:
            raise PeerDied(f"the {gone[0]} process is gone (its zenoh liveliness token disappeared)")

    def wait(predicate, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        with cv:
            if predicate():
                return
            inbox.watching = True
            try:
                while not predicate():
                    if not cv.wait(0.25):  # timed out: is everybody still there?
                        check()
                        if time.monotonic() > deadline:
                            raise ProtocolError(f"timed out after {timeout_s:.0f} s waiting for {what()}")
            finally:
                inbox.watching = False
    return wait, check


STALL_REPORT_S = 5.0  # a grant that takes longer than this (wall time) is reported


def _watch_stalls(node, stop_watch: threading.Event) -> None:
    """Report on stderr when no grant is published for :data:`STALL_REPORT_S` (or half the
    blocked-put bound, if less) of wall time: a slow subscriber holding zenoh's blocked puts, or
    a participant that hangs; and when it resumes."""
    from tools.runtime.zenoh_bus import block_wait_before_close_us

    report_s = min(STALL_REPORT_S, block_wait_before_close_us() / 2e6)
    last_step, since, reported = node.step_no, time.monotonic(), False
    while not stop_watch.wait(0.25):
        now = time.monotonic()
        if node.step_no != last_step:
            if reported:
                _say("sim", f"stalled: grant {last_step} resumed after {now - since:.1f} s of wall time")
            last_step, since, reported = node.step_no, now, False
        elif not reported and now - since > report_s:
            _say("sim", f"stalled: no grant for {report_s:.1f} s of wall time after grant {last_step} (a subscriber "
                        f"not keeping up? zenoh closes a link blocked for {block_wait_before_close_us() / 1e6:.0f} s)")
            reported = True


def run_sim(scenario: Scenario, port: int) -> int:
    stop = StopSignal()
    with ZenohBus("sim", "router", port) as bus:
        bus.watch_alive()
        missing = _wait_alive(bus, set(REQUIRED), STARTUP_TIMEOUT_S, stop)
        if stop:
            _say("sim", f"stopped by {stop.name} before the run started")
            return 1
        if missing:
            _say("sim", f"gave up after {STARTUP_TIMEOUT_S:.0f} s: no {', '.join(sorted(missing))} process joined on port {port}")
            return 1
        node = SimNode(composition.build_sim(scenario), bus, list(composition.PARTICIPANTS), scenario.epoch_ns,
                       scenario.end_ns, composition.HEARTBEAT_NS,
                       consumed_topics=composition.consumed_topics())
        node.wait, check = _make_waiter(node.inbox, bus, REQUIRED, STEP_TIMEOUT_S)
        bus.announce()
        stop_watch = threading.Event()
        threading.Thread(target=_watch_stalls, args=(node, stop_watch), name="stall-watch", daemon=True).start()
        try:
            while not stop and node.grant() is not None:
                pass
            if stop:  # collect the answers to the last grant, so the RunEnd counts every message
                node.collect()
        except (PeerDied, ProtocolError) as exc:
            _say("sim", f"aborting the run: {exc}")
            node.finish("aborted", str(exc))
            time.sleep(0.5)
            return 1
        finally:
            stop_watch.set()
        if stop:
            _say("sim", f"stopped by {stop.name} at grant {node.step_no}")
            node.finish("interrupted", f"the simulator was stopped by {stop.name}")
        # Let the recorder confirm before the router (this process) goes away.
        deadline = time.monotonic() + STEP_TIMEOUT_S
        while "recorder" in bus.alive() and time.monotonic() < deadline:
            time.sleep(0.05)
        return 1 if stop else 0


def run_participant(name: str, scenario: Scenario, port: int) -> int:
    stop = StopSignal()
    with ZenohBus(name, "client", port) as bus:
        bus.watch_alive()
        node = ParticipantNode(composition.build_participant(name, scenario), bus)
        node.wait, check = _make_waiter(node.inbox, bus, ("sim",), STEP_TIMEOUT_S)
        bus.announce()
        if _wait_alive(bus, {"sim"}, STARTUP_TIMEOUT_S, stop):
            _say(name, f"stopped by {stop.name}" if stop else f"no simulator on port {port} after {STARTUP_TIMEOUT_S:.0f} s")
            return 1
        cv = node.inbox.lock
        try:
            while True:
                with cv:
                    while not node.grants and node.run_end is None:
                        if not cv.wait(0.25):  # grants and the run end notify; a timeout checks the sim
                            check()
                        if stop:
                            raise PeerDied(f"stopped by {stop.name}")
                    grant = node.grants.popleft() if node.grants else None
                if grant is not None:
                    node.handle_grant(grant)
                    continue
                break
        except (PeerDied, ProtocolError) as exc:
            _say(name, f"stopping: {exc}")
            return 1
        if node.run_end.status != "completed":
            _say(name, f"run ended: {node.run_end.status}: {node.run_end.reason}")
            return 1
        return 0


def run_recorder(scenario: Scenario, port: int, path: str, manifest: dict[str, str]) -> int:
    rec = Recorder(path, manifest, threaded=True)
    ended = threading.Event()

    def on_payload(topic: str, payload: bytes) -> None:
        rec.on_payload(topic, payload)
        if topic == topics.RUN_END:
            ended.set()

    stop = StopSignal()
    reported_queue = False
    with ZenohBus("recorder", "client", port) as bus:
        bus.watch_alive()
        bus.subscribe(topics.ROOT, on_payload)
        bus.announce()
        if _wait_alive(bus, {"sim"}, STARTUP_TIMEOUT_S, stop):
            _say("recorder", f"stopped by {stop.name}" if stop else f"no simulator on port {port} after {STARTUP_TIMEOUT_S:.0f} s")
            rec.close(interrupted=f"stopped by {stop.name}" if stop else "no simulator")
            return 1
        while not ended.wait(0.25):
            if rec.pending() > RECORDER_QUEUE_REPORT and not reported_queue:
                reported_queue = True  # memory only: the transport is never held back
                _say("recorder", f"{rec.pending()} messages wait for the writer: the disk is slow")
            if stop:
                _say("recorder", f"stopped by {stop.name}: finishing the log")
                break
            if "sim" not in bus.alive():
                time.sleep(0.5)  # a RunEnd may still be in flight
                if not ended.is_set():
                    _say("recorder", "the sim process is gone before the end of the run")
                    rec.close(interrupted="the sim process is gone")
                    return 1
        # Wait for the writer to catch up and for every message the RunEnd counts (one routed
        # through the router may arrive just after it: seen for a last time request).
        deadline = time.monotonic() + 60
        late = time.monotonic() + RUN_END_STRAGGLER_S
        while (rec.pending() or (not rec.has_all_counted() and time.monotonic() < late)) and \
                time.monotonic() < deadline:
            time.sleep(0.02)
    check = rec.close(interrupted=f"the recorder was stopped by {stop.name}" if stop and not ended.is_set() else None)
    if stop and not ended.is_set():
        return 1
    if not check["ok"]:
        _say("recorder", f"MESSAGES LOST OR DUPLICATED: {describe_mismatch(check)}")
        return 1
    if check["run_end_status"] != "completed":
        _say("recorder", f"run {check['run_end_status']}: {check['run_end_reason']}")
        return 1
    return 0

