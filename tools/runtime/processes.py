"""Process main loops: one component (or the recorder) per OS process, over zenoh.

Each loop owns exactly one zenoh session (context-managed: an unclosed session hangs the
interpreter at exit). Wall-clock time appears here only as timeouts and liveness checks,
never in any component's logic.
"""
from __future__ import annotations

import signal
import struct
import sys
import threading
import time
from typing import Callable

from interfaces import topics
from interfaces.scenario import Scenario
from tools.runtime import composition
from tools.runtime.gc_tuning import tune_for_run
from tools.runtime.work_ahead import work_ahead_on_thread
from tools.runtime.node import ParticipantNode, ProtocolError, SimNode
from tools.runtime.zenoh_bus import BusRefused, ZenohBus, block_wait_before_close_us, provisional_grants_on

REQUIRED = ("flight", "ground", "recorder")
STARTUP_TIMEOUT_S = 120.0
STEP_TIMEOUT_S = 300.0
#: How long the recorder waits after RunEnd for the messages RunEnd counts (wall seconds).
DRAIN_TIMEOUT_S = 60.0
RECORDER_QUEUE_REPORT = 100_000  # messages waiting for the MCAP writer before the recorder says so
STALL_REPORT_S = 5.0  # a grant that takes longer than this (wall time) is reported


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


#: A stall before this grant is most likely a cold numba cache (the first run of a checkout).
EARLY_GRANTS = 50


def _watch_stalls(node, stop_watch: threading.Event) -> None:
    """Report on stderr when no grant is published for :data:`STALL_REPORT_S` (or half the
    blocked-put bound, if less) of wall time: a slow subscriber holding zenoh's blocked puts, or
    a participant that hangs; and when it resumes."""
    report_s = min(STALL_REPORT_S, block_wait_before_close_us() / 2e6)
    last_step, since, reported = node.step_no, time.monotonic(), False
    while not stop_watch.wait(0.25):
        now = time.monotonic()
        if node.step_no != last_step:
            if reported:
                _say("sim", f"stalled: grant {last_step} resumed after {now - since:.1f} s of wall time")
            last_step, since, reported = node.step_no, now, False
        elif not reported and now - since > report_s:
            bound = f"zenoh closes a link blocked for {block_wait_before_close_us() / 1e6:.0f} s"
            why = (f"the first run of a checkout compiles the numba kernels once, 15-30 s; "
                   f"or a subscriber not keeping up; {bound}" if last_step < EARLY_GRANTS
                   else f"a subscriber not keeping up? {bound}")
            _say("sim", f"stalled: no grant for {report_s:.1f} s of wall time after grant {last_step} ({why})")
            reported = True


def _say(name: str, text: str) -> None:
    print(f"epg {name}: {text}", file=sys.stderr, flush=True)


def _make_waiter(inbox, bus: ZenohBus, watch: tuple[str, ...], timeout_s: float, hold_s: float = 0.0,
                 restartable: tuple[str, ...] = ()):
    """(wait, check) for a node over zenoh. ``check`` raises PeerDied when a watched process
    is gone; a ``restartable`` one may be gone up to ``hold_s`` (the clock is held for it
    meanwhile: nobody gets a grant), reported as events in the log."""
    cv = inbox.lock
    gone_since: dict[str, float] = {}
    baseline: list[dict[str, int]] = []   # the deaths seen at the first check (start-up's are not counted)

    def check() -> None:
        gave_up = bus.put_gave_up()
        if gave_up is not None:
            raise PeerDied(f"a put to {gave_up[0]} waited {gave_up[1]:.1f} s, the blocked-put bound: zenoh gave up "
                           f"on a subscriber that did not keep up (dropped it, or closed the link), so what was "
                           f"sent there is lost")
        alive = bus.alive()
        deaths = bus.deaths()
        if not baseline:
            baseline.append(deaths)
        now = time.monotonic()
        for n in watch:
            if n in alive and deaths.get(n, 0) > baseline[0].get(n, 0) and n not in gone_since \
                    and (n not in restartable or hold_s <= 0):
                # gone and back between two checks: zenoh closed its link (a put to it blocked
                # past the bound, or the connection broke) and it connected again
                raise PeerDied(f"the {n} process lost its zenoh link and connected again (its liveliness token "
                               f"went and came back: a put to it blocked past the "
                               f"{block_wait_before_close_us() / 1e6:g} s bound, or its connection broke); "
                               f"what was sent to it meanwhile is lost")
            if n in alive:
                if n in gone_since:
                    away = now - gone_since.pop(n)
                    _say(bus.name, f"the {n} process is back after {away:.1f} s: the run goes on")
                    inbox.anomalies.add("participant_back", f"{n} rejoined after {away:.1f} s", severity="info")
                continue
            if n not in restartable or hold_s <= 0:
                raise PeerDied(f"the {n} process is gone (its zenoh liveliness token disappeared)")
            if n not in gone_since:
                gone_since[n] = now
                _say(bus.name, f"the {n} process is gone: holding the clock up to {hold_s:.0f} s for it to restart "
                               f"(it rebuilds itself from a recorder started with --history)")
                inbox.anomalies.add("participant_gone", f"{n} lost its liveliness token; clock held up to "
                                    f"{hold_s:.0f} s")
            elif now - gone_since[n] > hold_s:
                raise PeerDied(f"the {n} process is gone and did not restart within {hold_s:.0f} s")

    check.holding = lambda: bool(gone_since)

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
                        if gone_since:
                            deadline = time.monotonic() + timeout_s  # held: the step timeout restarts
                        if time.monotonic() > deadline:
                            raise ProtocolError(f"timed out after {timeout_s:.0f} s waiting for {what()}")
                if gone_since:
                    check()  # whoever was held for answered: report them back
            finally:
                inbox.watching = False
    return wait, check


class _Driven:
    """A node run on the transport's receiving thread: after each bundle, ``step()`` (the
    node's ``run_ready``) does what the bundle made ready (a grant answered, the next grant
    issued) where it arrived, with no hand-over to the main thread per grant; the main thread
    only watches (liveness, the step timeout, signals) and starts and stops it.

    ``step()`` returns True once the run has ended (:attr:`done`); an exception it raises is
    kept in :attr:`failure` (and ends it) for the main thread to report or raise.
    """

    def __init__(self, step: Callable[[], bool]) -> None:
        self._step = step
        self._lock = threading.Lock()
        self._started = False
        self._halted = False
        self.done = threading.Event()
        #: Set by :meth:`poke` (a sample on a plain key: ``epg replay`` feeding a participant):
        #: the main thread then runs the step (:func:`_watch`).
        self.woken = threading.Event()
        self.failure: BaseException | None = None

    def poke(self) -> None:
        self.woken.set()

    def start(self) -> None:
        """Run what is ready now (the first grant, or a restarted participant's re-lived steps)."""
        self._started = True
        self.pump()

    def pump(self) -> None:
        if not self._started or self._halted:
            return
        with self._lock:
            if self._halted or self.done.is_set():
                return
            try:
                if self._step():
                    self.done.set()
            except BaseException as exc:  # noqa: BLE001 - given to the main thread
                self.failure = exc
                self.done.set()

    def halt(self) -> None:
        """No more steps from the receiving thread (a step under way ends first)."""
        self._halted = True
        with self._lock:
            pass


def _watch(driven: _Driven, check, stop: StopSignal, stuck: Callable[[], tuple[object, str] | None],
           timeout_s: float) -> None:
    """The main thread while ``driven`` runs: every 0.25 s check the peers (``check`` raises
    :class:`PeerDied`), and raise :class:`ProtocolError` when the thing ``stuck()`` names (an
    identity, what it waits for) has not changed for ``timeout_s`` of wall time (unless the
    clock is held for a restarting peer). Returns when done or on a stop signal."""
    since, last = time.monotonic(), None
    while not driven.done.is_set():
        if driven.woken.wait(0.25):
            driven.woken.clear()
            driven.pump()
        if driven.done.is_set():  # (the peers may leave once the run has ended: no check then)
            break
        try:
            check()
        except PeerDied:
            if driven.done.is_set():  # it ended meanwhile, and the peer left for that reason
                break
            raise
        if stop:
            return
        now = time.monotonic()
        got = stuck()
        if got is None or getattr(check, "holding", lambda: False)() or last is None or got[0] != last:
            since, last = now, (got[0] if got is not None else None)
        elif now - since > timeout_s:
            raise ProtocolError(f"timed out after {timeout_s:.0f} s waiting for {got[1]}")


#: How long a starting participant waits for the recorder's answer about a run in progress.
HISTORY_TIMEOUT_S = 30.0


class History:
    """The recorder's copy of what a restarted participant needs (tools.runtime.node restore):
    every grant, the participant's inputs and what it published itself, in arrival order.

    Memory: about the log's size without the truth (a 101-day run: ~300,000 fixes, ~80 MB).
    """

    def __init__(self) -> None:
        from tools.runtime.credentials import consumed_topics, owner_of

        self._owner_of = owner_of
        self._wanted = {r: set(consumed_topics(r)) for r in composition.PARTICIPANTS}
        self._items: list[tuple[str, bytes]] = []

    def _for(self, role: str, topic: str) -> bool:
        return topic in self._wanted[role] or self._owner_of(topic) == role

    def add(self, topic: str, payload: bytes) -> None:
        if any(self._for(r, topic) for r in self._wanted):
            self._items.append((topic, payload))  # list.append is atomic: no lock in the callback

    def answer(self, key: str) -> bytes:
        role = key.rsplit("/", 1)[-1]
        if role not in self._wanted:
            return b""
        n = len(self._items)
        return pack_history([(t, p) for t, p in self._items[:n] if self._for(role, t)])


def pack_history(items: list[tuple[str, bytes]]) -> bytes:
    return b"".join(struct.pack(">HI", len(t.encode()), len(p)) + t.encode() + p for t, p in items)


def unpack_history(blob: bytes) -> list[tuple[str, bytes]]:
    out, i = [], 0
    while i + 6 <= len(blob):
        nt, np_ = struct.unpack_from(">HI", blob, i)
        i += 6
        out.append((blob[i:i + nt].decode(), blob[i + nt:i + nt + np_]))
        i += nt + np_
    return out


def _refused_is_one_line(name: str):
    """A session that cannot open (no router, credentials refused): one line, exit 1."""
    def wrap(fn):
        def run(*args, **kwargs) -> int:
            try:
                return fn(*args, **kwargs)
            except BusRefused as exc:
                _say(name(args), f"{exc} (no router there, or it refused this process's bus credentials)")
                return 1
        run.__doc__, run.__name__ = fn.__doc__, fn.__name__
        return run
    return wrap


@_refused_is_one_line(lambda a: "sim")
def run_sim(scenario: Scenario, port: int, credentials=None, rejoin_timeout_s: float = 0.0) -> int:
    """The simulator process; ``rejoin_timeout_s`` > 0: hold the clock that long for a lost
    flight or ground process to be started again (0: a lost participant ends the run)."""
    stop = StopSignal()
    with ZenohBus("sim", "router", port, credentials, bundles="sim") as bus:
        bus.watch_alive()
        # Build the simulator (its imports and models: ~1 s) while the others start, not after.
        # Its work-ahead runs on a worker thread (as in-process): the main thread answers the
        # participants' requests at once instead of after a segment's integration (101-day
        # default run, 2 idle cores, no report: 36.1-36.9 s -> 29.8-32.5 s; the same messages).
        truth = composition.build_sim(scenario)
        truth.prepare_bodies = True   # the bodies encoded on the worker, off the grant chain
        sim = work_ahead_on_thread(truth)
        node = SimNode(sim, bus, list(composition.PARTICIPANTS), scenario.epoch_ns,
                       scenario.end_ns, composition.HEARTBEAT_NS,
                       consumed_topics=composition.consumed_topics(), wake_topics=composition.wake_topics(),
                       provisional_periods=composition.provisional_periods(scenario)
                       if provisional_grants_on() else None,
                       inputs_of=composition.inputs_of(), follows=composition.followed_answers())
        node.wait, check = _make_waiter(node.inbox, bus, REQUIRED, STEP_TIMEOUT_S, rejoin_timeout_s,
                                        composition.PARTICIPANTS)
        missing = _wait_alive(bus, set(REQUIRED), STARTUP_TIMEOUT_S, stop)
        if stop:
            _say("sim", f"stopped by {stop.name} before the run started")
            return 1
        if missing:
            _say("sim", f"gave up after {STARTUP_TIMEOUT_S:.0f} s: no {', '.join(sorted(missing))} process joined on port {port}")
            return 1
        driven = _Driven(node.run_ready)
        bus.after_bundle(driven.pump, plain=driven.poke)
        bus.coalesce(("recorder",))   # a pump's commits reach the recorder in one bundle
        bus.hold_back("recorder")     # ... and several pumps' in one (ZenohBus.hold_back)
        tune_for_run()   # the collector's passes out of the loop's way (tools.runtime.gc_tuning)
        bus.announce()
        stop_watch = threading.Event()
        threading.Thread(target=_watch_stalls, args=(node, stop_watch), name="stall-watch", daemon=True).start()

        def waiting_for():
            step = node.step_no - 1
            return (step, f"time requests for grant {step} from {', '.join(node.addressed) or 'nobody'} and what they count")
        try:
            driven.start()   # the first grant; the others are issued as the answers arrive
            _watch(driven, check, stop, waiting_for, STEP_TIMEOUT_S)
            driven.halt()
            if driven.failure is not None:
                raise driven.failure
            if stop and not node.finished:  # collect the answers to the last grant: the RunEnd counts every message
                node.collect()
        except (PeerDied, ProtocolError) as exc:
            driven.halt()
            _say("sim", f"aborting the run: {exc}")
            node.finish("aborted", str(exc))
            time.sleep(0.5)
            return 1
        finally:
            driven.halt()
            stop_watch.set()
            if hasattr(sim, "close"):
                sim.close()     # the worker thread ends with the loop (a worker failure is raised here)
        if stop:
            _say("sim", f"stopped by {stop.name} at grant {node.step_no}")
            node.finish("interrupted", f"the simulator was stopped by {stop.name}")
        # Let the recorder confirm before the router (this process) goes away.
        deadline = time.monotonic() + STEP_TIMEOUT_S
        while "recorder" in bus.alive() and time.monotonic() < deadline:
            time.sleep(0.05)
        return 1 if stop else 0


def _warm_kernels_beside(name: str) -> None:
    """On a cold numba cache, compile this participant's kernels on a daemon thread while the
    simulator compiles the truth's (``ground.warm``): the first run of a checkout then pays
    for the two compiles side by side, not one after the other (a call that comes first
    waits on numba's compiler lock and finds the kernel compiled; no result changes)."""
    if not composition.cold_kernels(name):
        return

    def warm() -> None:
        try:
            composition.warm_kernels(name)
        except Exception as exc:   # the kernel's own first call compiles it (and reports) as before
            _say(name, f"note: compiling the numba kernels ahead failed ({type(exc).__name__}: {exc})")

    threading.Thread(target=warm, name=f"{name}-warm-kernels", daemon=True).start()


@_refused_is_one_line(lambda a: a[0])
def run_participant(name: str, scenario: Scenario, port: int, credentials=None) -> int:
    stop = StopSignal()
    with ZenohBus(name, "client", port, credentials, bundles=name) as bus:
        bus.watch_alive()
        node = ParticipantNode(composition.build_participant(name, scenario), bus,
                               follows=composition.followed_answers().get(name, ()))
        node.wait, check = _make_waiter(node.inbox, bus, ("sim",), STEP_TIMEOUT_S)
        # A run in progress (this process was restarted): re-live it from the recorder's
        # history before announcing, so the simulator, which holds the clock, sees us back
        # only once we can answer. At a fresh start the history has no grant.
        from tools.runtime.credentials import HISTORY

        driven = _Driven(node.run_ready)
        bus.after_bundle(driven.pump, plain=driven.poke)
        for blob in bus.query(HISTORY.format(role=name), HISTORY_TIMEOUT_S):
            done = node.restore(unpack_history(blob))
            if done["grants"]:
                _say(name, f"rejoining a run in progress: {done['grants']} grants, {done['inputs']} inputs and "
                           f"{done['own']} own messages from the recorder; answering from grant {done['answered']}")
        tune_for_run()
        bus.announce()
        _warm_kernels_beside(name)
        if _wait_alive(bus, {"sim"}, STARTUP_TIMEOUT_S, stop):
            _say(name, f"stopped by {stop.name}" if stop else f"no simulator on port {port} after {STARTUP_TIMEOUT_S:.0f} s")
            return 1
        def waiting_for():
            try:
                head = node.grants[0]
            except IndexError:  # none queued (or just taken by the receiving thread)
                return None
            return (head, f"{name}: inputs of grant {head.step} "
                          f"({node.inbox.missing(head.published, node.input_topics)})")
        try:
            driven.start()   # re-lived grants of a restart; the others are answered as they arrive
            _watch(driven, check, stop, waiting_for, STEP_TIMEOUT_S)
            driven.halt()
            if stop:
                raise PeerDied(f"stopped by {stop.name}")
            if driven.failure is not None:
                raise driven.failure
        except (PeerDied, ProtocolError) as exc:
            _say(name, f"stopping: {exc}")
            return 1
        finally:
            driven.halt()
        if node.run_end.status != "completed":
            _say(name, f"run ended: {node.run_end.status}: {node.run_end.reason}")
            return 1
        return 0


def who_sent_what(check: dict) -> str:
    """The count check's differences, each with its publisher (the topic's owner: the router
    lets no one else publish there)."""
    from tools.runtime.credentials import owner_of
    from tools.runtime.recorder import describe_mismatch

    if check["run_end_status"] == "missing" or not check["differences"]:
        return describe_mismatch(check)
    parts = [f"{owner_of(t)} published {d['published']} on {t}, the log has {d['recorded']}"
             for t, d in check["differences"].items()]
    parts += check["sequence_gaps"]
    return "; ".join(parts[:6]) + (" ..." if len(parts) > 6 else "")


def drain_counted(rec, stop, timeout_s: float, interrupted: bool) -> None:
    """Wait (the recorder, after the RunEnd) until the writer's queue is empty and, unless
    ``interrupted``, the log holds every message the RunEnd counts; at most ``timeout_s``, and
    no longer than a stop signal: ``epg run`` sends SIGTERM 2 s after the simulator is gone and
    kills a recorder that has not ended :data:`tools.runtime.orchestrator.STOP_GRACE_S` later,
    so a recorder still waiting for messages zenoh dropped (an aborted run's) would be killed
    with its file unfinished. On the signal it goes on to close: the file gets everything that
    came, and the count check says what did not."""
    deadline = time.monotonic() + timeout_s
    while (rec.pending() or (not interrupted and not rec.has_all_counted())) and not stop \
            and time.monotonic() < deadline:
        time.sleep(0.02)


@_refused_is_one_line(lambda a: "recorder")
def run_recorder(scenario: Scenario, port: int, path: str, manifest: dict[str, str], credentials=None,
                 keep_history: bool = False) -> int:
    """The recorder process; ``keep_history``: also keep in memory, and serve, what a
    restarted flight or ground needs to rejoin (``epg record --history``)."""
    from tools.runtime.recorder import Recorder  # here: mcap is the recorder process's import only

    rec = Recorder(path, manifest, threaded=True)
    ended = threading.Event()

    history = History() if keep_history else None

    def on_payload(topic: str, payload: bytes) -> None:
        rec.on_payload(topic, payload)
        if history is not None:
            history.add(topic, payload)
        if topic == topics.RUN_END:
            ended.set()

    from tools.runtime.credentials import HISTORY

    stop = StopSignal()
    reported_queue = False
    with ZenohBus("recorder", "client", port, credentials, bundles="recorder") as bus:
        bus.watch_alive()
        bus.subscribe(topics.ROOT, on_payload)
        bus.on_refused(lambda kind, text, topic, payload: rec.on_refused(topic, payload, f"{kind}: {text}"))
        if history is not None:
            bus.serve(HISTORY.format(role="*"), history.answer)
        tune_for_run()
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
        # RunEnd carries every publisher's totals, but only the simulator's own messages are
        # ordered before it on this link: a participant's last messages, forwarded by the
        # router, may arrive after it (the router can hand them to the simulator first, which
        # then ends the run). So wait until the log holds the announced totals (or a bound).
        interrupted = bool(stop) and not ended.is_set()   # no RunEnd is coming: write what came
        drain_counted(rec, stop, DRAIN_TIMEOUT_S, interrupted)
    check = rec.close(interrupted=f"the recorder was stopped by {stop.name}" if stop and not ended.is_set() else None)
    if stop and not ended.is_set():
        return 1
    if not check["ok"]:
        _say("recorder", f"MESSAGES LOST OR DUPLICATED: {who_sent_what(check)}")
        return 1
    if check["run_end_status"] != "completed":
        _say("recorder", f"run {check['run_end_status']}: {check['run_end_reason']}")
        return 1
    return 0

