"""The zenoh transport: the Bus protocol over an Eclipse Zenoh session (the only zenoh import).

Topology: the simulator's session is a router listening on tcp/127.0.0.1:PORT; every other
process is a client connecting to it (a client waits up to CONNECT_TIMEOUT_S until the
router is up: a natural start barrier). With credentials (tools/runtime/credentials.py)
the router authenticates each client and lets it put only on the topics it owns.
Multicast and gossip scouting are off and the endpoint is pinned to loopback, so parallel
runs never find each other. Publications are RELIABLE (zenoh's default) with congestion
control BLOCK (DROP, zenoh's default, loses messages under load), and the time a blocked
put may wait before the link is closed is raised from zenoh's 5 s to a bound
(:data:`BLOCK_WAIT_BEFORE_CLOSE_US`) far above anything this system's own subscribers need
(the recorder only enqueues in its callback), which still stops a foreign slow subscriber
from holding the run for good.

One put per receiver and step (:mod:`interfaces.bundle`): the run's processes
(``bundles=<receiver>``) send a step's frames (:mod:`interfaces.codec`) as one bundle to
each receiver that takes any of them, and listen on ``epg/*/to/<themselves>`` alone (a
101-day run: ~55,000 receptions instead of ~134,000; zenoh loop 21.4 -> 20.2 s). The
simulator holds the frames of a participant its grant leaves out for that participant's
next bundle, relays the participants' bundles to the recorder inside its own (one recorder
bundle a grant, not three; and up to 16 of those as one, :meth:`ZenohBus.hold_back`) and
sends the progress display one clock in :data:`WATCH_EVERY`: ~25,000 receptions a run.
Tools, replay and benchmarks use plain topic keys (``bundles=None``).

No writer-side filtering: every frame goes out through ``Session.put``, never through a
declared ``Publisher``. Since zenoh 1.0 a client sends every session put to its router,
which routes it by the subscriptions it knows; a declared publisher instead filters its
writes by what it has heard of matching subscribers, and a publisher declared just before
its first put dropped that sample under load (``epg/flight/burn_plan`` seq 0 was lost that
way). Sending through the router is sound here because every process declares its
subscriptions before its liveliness token on the same link (declarations are FIFO), and
the simulator starts the run only once it has seen every token: by then the router knows
every subscriber. ``epg bench stress`` measures it.

Liveliness: each process declares ``epg/alive/<name>``; a process that dies loses its
token at once, which the others see and report by name.

Where the zenoh overhead goes (issue 12, measured; keep what pays). zenoh-python runs each
subscriber's callback on a Python thread of its own ("pyo3-closure"), fed by zenoh's
receiving thread: tens of microseconds of CPU per sample even when the callback does almost
nothing, i.e. thread wake-ups and GIL hand-overs, whatever the sample's size. Hence the
bundles above, and the nodes running on that thread (``processes._Driven``: a grant is
answered, and the next grant issued, where the bundle that completes it arrives, with no
hand-over to the main thread: zenoh loop 20.2 -> 18.7 s). Alternatives tried on 30-day runs
(A/B interleaved, 3 each) that were *not* better and are not used: the callback on zenoh's
receiving thread (``Callback(indirect=False)``, the GIL taken from a foreign thread: best
loop 7.6 -> 9.6 s, CPU 14.8 -> 15.6 s); the samples only queued there and the callbacks run
by the node's main thread while it waits (slower); ``express`` for the step-ending messages
(a bare Python ping-pong's round trip 280 -> 110 us, but whole runs ~10 % slower); a 0.5-1 ms
GIL switch interval (no change); zenoh's ``lowlatency`` transport (``qos`` off: no transmission
pipeline, the caller writes to the socket; 2026-12-24, 30-day runs, 3 pairs: best loop 11.25 vs
11.31 s, and one of its three runs stalled at grant ~2,020 for want of a message); a lower
priority (nice 10) for the truth's work-ahead thread or for the recorder (no change: the run
is short of CPU, not of scheduling); 2026-12-25, ``express`` and ``indirect=False`` again, and
more (README, Speed: none measurably better; a grant costs ~0.8 ms more over zenoh, most of it
threads waiting for a core after their wake-ups). A declared publisher saves ~0.1-0.4 us of the caller's CPU per put against the first-sample
risk above. Only the progress display polls (:meth:`ZenohBus.latest`: no thread per grant).
"""
from __future__ import annotations

import json
import os
import sys
import threading
import time
from typing import Callable

import zenoh

from interfaces import bundle
from interfaces.bus import Callback, key_matches
from interfaces.topics import ALIVE, RUN_END
from tools.runtime.credentials import owner_of
from tools.runtime.stuck_put import PutWatch

#: A client waits this long for its router (started in any order), or for the router to
#: accept its credentials: a refused client fails after it, naming the port and its name.
CONNECT_TIMEOUT_S = 120.0
#: Bound on how long one blocked put may hold the run (a subscriber too slow to keep up, e.g.
#: 50 ms per message, stalled a run for good with 10 min here): zenoh then gives up on that
#: subscriber (drops the message for it, or closes its link). Never a silent loss: a put that
#: waited the bound out ends the run naming its key (``tools.runtime.stuck_put``), as does a
#: component whose liveliness token goes; the simulator reports every stall longer than a
#: few seconds. ``$EPG_ZENOH_BLOCK_BOUND_S`` overrides it (seconds).
BLOCK_WAIT_BEFORE_CLOSE_US = 60_000_000
#: A client's connect retry while its router is not listening yet (zenoh's default starts at 1 s
#: and doubles, so a router up 1.3 s after its clients was found at 3 s; this finds it at ~1.4 s).
CONNECT_RETRY = {"period_init_ms": 50, "period_max_ms": 250, "period_increase_factor": 1.5}
BLOCK_BOUND_ENV = "EPG_ZENOH_BLOCK_BOUND_S"
#: The progress display (receiver ``watch``) is sent one step's clock in this many (and the
#: run end): ~250 a 101-day run instead of 7,800, each a wake-up of ``epg run``'s process.
WATCH_EVERY = 32
#: A receiver's deferred sections are sent anyway once they would pass this size (a ground
#: with no contact for weeks), far below what a receiver takes (``bundle.MAX_BUNDLE_BYTES``).
MAX_HELD_BYTES = 8 << 20
#: The simulator's bundles to the recorder (:meth:`ZenohBus.hold_back`) wait and go as one
#: once this many are held, or they pass :data:`HOLD_BACK_BYTES`, or the oldest has waited
#: :data:`HOLD_BACK_WALL_S` of wall time, or the run end is among them;
#: ~4,300 puts to the recorder a 101-day run before (16 as one: zenoh loop -7 %, CPU of all
#: processes -8 %, 6 interleaved pairs).
HOLD_BACK_BUNDLES = 16
HOLD_BACK_BYTES = 512 << 10
#: (wall time: when the transport sends, never what; the recorder orders by the grants)
HOLD_BACK_WALL_S = 0.05


def make_config(mode: str, port: int, credentials=None, role: str | None = None,
                connect_timeout_s: float = CONNECT_TIMEOUT_S) -> zenoh.Config:
    """Router or client on loopback ``port``; with ``credentials`` (tools.runtime.credentials),
    a router authenticates its clients and applies the access-control list, and a client
    logs in as ``role``."""
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    endpoint = [f"tcp/127.0.0.1:{int(port)}"]
    if mode == "router":
        conf.insert_json5("listen/endpoints", json.dumps(endpoint))
    else:
        conf.insert_json5("connect/endpoints", json.dumps(endpoint))
        conf.insert_json5("connect/timeout_ms", str(int(connect_timeout_s * 1000)))
        # zenoh retries a refused connect after 1 s, then 2 s, 4 s...: a client started with its
        # router (which is still importing) joined ~3 s late. Retry every 50..250 ms instead.
        conf.insert_json5("connect/retry", json.dumps(CONNECT_RETRY))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    conf.insert_json5("transport/link/tx/queue/congestion_control/block/wait_before_close",
                      str(block_wait_before_close_us()))
    if credentials is not None:
        from tools.runtime import credentials as cred

        if mode == "router":
            cred.secure_router(conf, credentials)
        else:
            cred.secure_client(conf, credentials, role)
    return conf


class _HeldBack:
    """What waits for one held-back receiver (:meth:`ZenohBus.hold_back`): its sections in order,
    how many bundles and bytes they were, and since when (``time.monotonic``) the oldest waits."""

    __slots__ = ("sections", "bundles", "size", "since")

    def __init__(self, since: float) -> None:
        self.sections: list[tuple[str, bytes]] = []
        self.bundles = 0
        self.size = 0
        self.since = since


class BusRefused(RuntimeError):
    """The session could not open: no router, or the router refused our credentials."""


#: ``0`` in the environment: the simulator sends no provisional grants (``tools.runtime.node.SimNode``:
#: the same messages, about half the round trips; on by default). They were opt-in while a
#: subscriber that did not keep up (50 ms a message) made 5 loaded runs in ~50 hang in a zenoh
#: put that never returned (zenoh issue #1876's family; README, Speed): an observer is now sent
#: none of the run's bundles, and a stuck put ends its process in one line (``tools.runtime.stuck_put``).
PROVISIONAL_ENV = "EPG_PROVISIONAL_GRANTS"


def provisional_grants_on() -> bool:
    """``$EPG_PROVISIONAL_GRANTS``: unset or ``1`` on, ``0`` off; ValueError otherwise."""
    text = os.environ.get(PROVISIONAL_ENV, "1").strip()
    if text not in ("0", "1"):
        raise ValueError(f"${PROVISIONAL_ENV}={text!r}: give 1 (on, the default) or 0 (off)")
    return text == "1"


def check_env() -> None:
    """The environment switches of a zenoh run (``$EPG_ZENOH_BLOCK_BOUND_S``,
    ``$EPG_PROVISIONAL_GRANTS``), checked before anything starts: :class:`tools.errors.InputError`
    naming the bad one (one line, exit 2, from the command line)."""
    from tools.errors import InputError

    try:
        block_wait_before_close_us()
        provisional_grants_on()
    except ValueError as exc:
        raise InputError(str(exc)) from None


def block_wait_before_close_us() -> int:
    """The blocked-put bound in microseconds (``$EPG_ZENOH_BLOCK_BOUND_S``, else the default)."""
    text = os.environ.get(BLOCK_BOUND_ENV, "").strip()
    if not text:
        return BLOCK_WAIT_BEFORE_CLOSE_US
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0.01 <= value <= 86_400:
        raise ValueError(f"${BLOCK_BOUND_ENV}={text!r}: give seconds between 0.01 and 86400")
    return int(value * 1e6)


#: Whose bundles the simulator relays to the recorder (see :meth:`ZenohBus.publish_many`).
RELAYED_FROM = ("flight", "ground")


class ZenohBus:
    """Bus over one zenoh session. Use as a context manager: sessions must be closed.

    Two ways to be on the bus:

    - ``bundles=None`` (tools, replay, benchmarks): one zenoh publication per frame on its
      topic's key, and one zenoh subscriber per :meth:`subscribe`;
    - ``bundles=<receiver>`` (the run's own processes): :meth:`publish_many` sends a step's
      frames as one bundle per receiver that takes any of them (:mod:`interfaces.bundle`,
      routed by :func:`tools.runtime.credentials.bundle_receivers`), on
      ``epg/<name>/to/<receiver>``; this bus listens on ``epg/*/to/<bundles>`` alone and hands
      each section to the callbacks whose key expression matches its topic, after checking
      that the sender owns that topic. Refusals (a malformed bundle, a section on somebody
      else's topic) are counted in :attr:`refused`, told once per kind on stderr and given to
      the sinks of :meth:`on_refused` (the recorder's rejected records).
    """

    def __init__(self, name: str, mode: str, port: int, credentials=None,
                 connect_timeout_s: float = CONNECT_TIMEOUT_S, bundles: str | None = None) -> None:
        """``credentials``: the run's bus credentials (None: an open bus, for benchmarks); a
        client logs in with the role its name implies (a component's own, else observer).
        ``bundles``: the receiver this process listens as (see the class), None: no bundles."""
        from tools.runtime.credentials import role_of

        if bundles is not None and bundles not in bundle.RECEIVERS:
            raise ValueError(f"bundles={bundles!r}: not one of {', '.join(bundle.RECEIVERS)}")
        self.bundles = bundles
        #: ``publish_many`` takes ``skip`` and ``direct`` (the time protocol's provisional grants).
        self.direct_sections = bundles is not None
        self._local: list[tuple[str, Callback]] = []
        self._route: dict[str, list[Callback]] = {}
        self._receivers: dict[str, tuple[str, ...]] = {}
        self._held: dict[str, list[tuple[str, bytes]]] = {}   # per receiver, deferred sections
        self._held_bytes: dict[str, int] = {}
        self._watch_steps = -1
        #: The recorder's copy of a participant's sections goes through the simulator (one
        #: bundle a grant to the recorder, not three): participants send them to ``sim``,
        #: which relays each bundle it received, unchanged, as a section of its next bundle to
        #: the recorder (whose checks see it as if it had come directly).
        self._relay_out = bundles in ("flight", "ground")
        self._relay_in = bundles == "sim"
        self._relay: list[tuple[str, bytes]] = []
        #: Receivers whose bundles sent while a received bundle is handled (the node's steps
        #: that bundle made ready, :meth:`after_bundle`) go as one, once it is handled
        #: (:meth:`coalesce`); the sections held meanwhile, and whether this thread holds them.
        self._coalesce_to: frozenset[str] = frozenset()
        self._coalesced: dict[str, list[tuple[str, bytes]]] = {}
        self._pumping = threading.local()
        self._out_lock = threading.Lock()
        #: Receivers whose bundles wait to go several as one (:meth:`hold_back`): their limits,
        #: what waits (sections, bundles, bytes), and the thread that sends them when they wait too long.
        self._hold_back: dict[str, tuple[int, int, float]] = {}
        self._holding: dict[str, _HeldBack] = {}
        self._hold_cv = threading.Condition(self._out_lock)
        self._hold_thread: threading.Thread | None = None
        self._closing = False
        self._bundle_sub = None
        self.refused: dict[str, int] = {}
        self._refusal_sinks: list[Callable[[str, str, str, bytes], None]] = []
        self._after_bundle: list[Callable[[], None]] = []
        self._after_plain: list[Callable[[], None]] = []
        #: A put of the run's bundles still under way well past the blocked-put bound is stuck
        #: inside zenoh: the process then ends in one line (:mod:`tools.runtime.stuck_put`).
        self._put_watch = PutWatch(name, block_wait_before_close_us() / 1e6)

        self.name = name
        try:
            self._session = zenoh.open(make_config(mode, port, credentials, role_of(name), connect_timeout_s))
        except zenoh.ZError as exc:
            raise BusRefused(f"cannot open a zenoh {mode} session on port {port} as {name!r}: "
                             f"{str(exc).split(' at ')[0]}") from None
        self._subs: list = []
        self.callback_errors: dict[str, int] = {}
        self._token = None
        self._alive: set[str] = set()
        self._deaths: dict[str, int] = {}
        self._alive_cv = threading.Condition()
        self._alive_sub = None
        self._on_death: list[Callable[[str], None]] = []

    def __enter__(self) -> "ZenohBus":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def publish(self, topic: str, payload: bytes) -> None:
        if self.bundles is not None:
            self.publish_many([(topic, payload)])
            return
        self._session.put(topic, payload, congestion_control=zenoh.CongestionControl.BLOCK)

    def publish_many(self, items: list[tuple[str, bytes]], defer=(), skip=(), direct=None) -> None:
        """Send (topic, frame) pairs in order: with bundles, one bundle per receiver (receivers
        in :data:`interfaces.bundle.RECEIVERS` order, each bundle's sections in ``items`` order).

        ``defer``: receivers whose sections wait for the next bundle sent to them (the
        simulator's participants its grant leaves out: they need them at their next grant;
        a receiver's held sections go first, in order). The progress display (``watch``) gets
        the clock of one step in :data:`WATCH_EVERY` (and the run end): it shows the newest.
        ``skip``: receivers that get none of ``items`` (they have them already); ``direct``:
        per receiver, sections for it alone, after its others (provisional grants,
        ``tools.runtime.node.SimNode``)."""
        if self.bundles is None:
            for topic, payload in items:
                self._session.put(topic, payload, congestion_control=zenoh.CongestionControl.BLOCK)
            return
        with self._out_lock:
            self._publish_bundles(items, defer, skip, direct)

    def _publish_bundles(self, items: list[tuple[str, bytes]], defer, skip=(), direct=None) -> None:
        per: dict[str, list[tuple[str, bytes]]] = {}
        if self._relay:   # (the simulator) what the participants sent it, for the recorder, first
            per["recorder"], self._relay = self._relay, []
        held = self._held
        for dst in [d for d in held if d not in defer]:
            per[dst] = held.pop(dst)
        receivers = self._receivers
        for item in items:
            to = receivers.get(item[0])
            if to is None:
                from tools.runtime.credentials import bundle_receivers

                to = bundle_receivers(item[0])
                if self._relay_out:   # the recorder's copy goes through the simulator
                    to = tuple(dict.fromkeys("sim" if d == "recorder" else d for d in to))
                receivers[item[0]] = to
            for dst in to:
                if skip and dst in skip:
                    continue
                got = per.get(dst)
                if got is None:
                    per[dst] = [item]
                else:
                    got.append(item)
        for dst in defer:
            sections = per.get(dst)
            if not sections:
                continue
            size = self._held_bytes.get(dst, 0) + sum(len(f) for _, f in sections)
            if size <= MAX_HELD_BYTES:
                held.setdefault(dst, []).extend(per.pop(dst))
                self._held_bytes[dst] = size
            elif dst in held:   # sent now, the held ones first (early input is harmless, a huge bundle is not)
                per[dst] = held.pop(dst) + sections
        if direct:
            for dst, sections in direct.items():
                per.setdefault(dst, []).extend(sections)
        for dst in per:
            self._held_bytes.pop(dst, None)
        watch = per.get("watch")
        if watch is not None:
            self._watch_steps += 1
            if self._watch_steps % WATCH_EVERY and all(t != RUN_END for t, _ in watch):
                del per["watch"]
        coalesce = self._coalesce_to if getattr(self._pumping, "on", False) else ()
        for dst in bundle.RECEIVERS:
            sections = per.get(dst)
            if sections and dst in coalesce:
                self._coalesced.setdefault(dst, []).extend(sections)
            elif sections:
                self._put_bundle(dst, sections)

    def _put_bundle(self, dst: str, sections: list[tuple[str, bytes]]) -> None:
        """One bundle to receiver ``dst`` (with ``_out_lock`` held), its put timed by the
        stuck-put watch; for a receiver held back (:meth:`hold_back`), kept with those before
        it until one of the limits says they go."""
        limits = self._hold_back.get(dst)
        if limits is not None:
            held = self._holding.get(dst)
            if held is None:   # the oldest starts waiting: the hold-back thread's clock runs
                held = self._holding[dst] = _HeldBack(time.monotonic())
                self._hold_cv.notify()
            held.sections += sections
            held.bundles += 1
            held.size += sum(len(f) for _, f in sections)
            if held.bundles < limits[0] and held.size < limits[1] and all(t != RUN_END for t, _ in sections):
                return
            sections = self._holding.pop(dst).sections
        self._put_now(dst, sections)

    def _put_now(self, dst: str, sections: list[tuple[str, bytes]]) -> None:
        """The put itself (with ``_out_lock`` held)."""
        key = bundle.key(self.name, dst)
        data = bundle.pack(sections)
        self._put_watch.begin(key)
        try:
            self._session.put(key, data, congestion_control=zenoh.CongestionControl.BLOCK)
        finally:
            self._put_watch.end()

    def subscribe(self, key_expr: str, callback: Callback) -> None:
        def on_sample(sample) -> None:
            self._deliver(callback, str(sample.key_expr), sample.payload.to_bytes())
            for done in self._after_plain:
                done()

        if self.bundles is not None:
            self._local.append((key_expr, callback))
            self._route = {}
            if self._bundle_sub is None:
                self._bundle_sub = self._session.declare_subscriber(bundle.key("*", self.bundles), self._on_bundle)
            if "*" in key_expr:
                return
            # A topic's own key too (no run process puts there: nothing arrives in a run), for
            # what publishes on plain keys: ``epg replay`` feeding a live participant.
        self._subs.append(self._session.declare_subscriber(key_expr, on_sample))

    def _deliver(self, callback: Callback, topic: str, payload: bytes) -> None:
        # A transport callback never raises (zenoh would only log it, and a dead
        # callback loses everything after): the nodes refuse bad input themselves,
        # this is the last guard, counted and reported once per topic.
        try:
            callback(topic, payload)
        except Exception as exc:  # noqa: BLE001
            n = self.callback_errors.get(topic, 0) + 1
            self.callback_errors[topic] = n
            if n == 1:
                print(f"epg {self.name}: a message on {topic} raised {type(exc).__name__}: {exc} "
                      f"(dropped; further ones on this topic are counted)", file=sys.stderr, flush=True)

    def _sections(self, sample) -> list[tuple[str, bytes]]:
        """A received bundle's sections whose topics its sender owns (the rest refused)."""
        return self._sections_of(str(sample.key_expr), sample.payload.to_bytes())

    def _sections_of(self, where: str, data: bytes, relayed: bool = False) -> list[tuple[str, bytes]]:
        src = (bundle.sender_of(where) or ("?", "?"))[0]
        if self._relay_in and not relayed and src in RELAYED_FROM:
            with self._out_lock:
                self._relay.append((where, data))   # for the recorder, as it came
        try:
            sections = bundle.unpack(data)
        except bundle.BundleError as exc:
            self._refuse("input_bad_bundle", f"bundle on {where} refused: {exc}", where, data)
            return []
        good = []
        unwrap = src == "sim" and self.bundles == "recorder" and not relayed
        for topic, frame in sections:
            if unwrap and (bundle.sender_of(topic) or ("?",))[0] in RELAYED_FROM:
                # A participant's bundle the simulator relays, unchanged: checked as if it came here.
                good += self._sections_of(topic, frame, relayed=True)
                continue
            if owner_of(topic) != src:
                self._refuse("input_forged_section", f"a bundle from {src} ({where}) carries {topic!r}, "
                                                     f"a topic {src} does not own (refused)", topic, frame)
                continue
            good.append((topic, frame))
        return good

    def _on_bundle(self, sample) -> None:
        try:
            sections = self._sections(sample)
        except Exception as exc:  # noqa: BLE001 - a transport callback never raises
            self._refuse("input_bad_bundle", f"bundle on {sample.key_expr} refused ({type(exc).__name__}: {exc})",
                         str(sample.key_expr), b"")
            return
        for topic, frame in sections:
            route = self._route.get(topic)
            if route is None:
                route = [cb for k, cb in self._local if key_matches(k, topic)]
                if len(self._route) < 4096:  # (a bound: a sender may name many topics of its own)
                    self._route[topic] = route
            for cb in route:
                self._deliver(cb, topic, frame)
        self._pumping.on = True
        try:
            for done in self._after_bundle:
                done()
        finally:
            self._pumping.on = False
        if self._relay or self._coalesced:
            # What the steps sent the coalesced receivers, in one bundle; and a relayed bundle
            # not taken by one of ours (the step waits for another answer): the recorder gets
            # it now, so its history (a restarted participant's) never lags what we hold.
            with self._out_lock:
                out, self._coalesced = self._coalesced, {}
                if self._relay:
                    out.setdefault("recorder", []).extend(self._relay)
                    self._relay = []
                for dst in bundle.RECEIVERS:
                    if out.get(dst):
                        self._put_bundle(dst, out[dst])

    def coalesce(self, receivers: tuple[str, ...]) -> None:
        """Send ``receivers`` (the simulator: the recorder) what a received bundle's steps
        publish as one bundle once that bundle is handled, not one per step: each put gives up
        the GIL, and getting it back from the truth's worker thread, on the grant chain, took
        ~0.2 ms at the median and ~1.9 ms at the 90th percentile (40-day run, 2,957 puts to the
        recorder, 1.7 s of wall, 0.34 s of CPU). The sections, their order and the checks are
        the same; a crash loses at most one bundle's steps more."""
        self._coalesce_to = frozenset(receivers)

    def hold_back(self, receiver: str, bundles: int = HOLD_BACK_BUNDLES, max_bytes: int = HOLD_BACK_BYTES,
                  wall_s: float = HOLD_BACK_WALL_S) -> None:
        """Send ``receiver`` (the simulator: the recorder, which needs everything but nothing at
        once) its bundles several as one: held until ``bundles`` of them or ``max_bytes`` wait,
        the oldest has waited ``wall_s``, a run end is among them, or the bus closes. The
        sections and their order are those of the bundles one by one (the recorder's checks and
        log are the same); each put saved is a wake-up of the recorder and a hand-over of the
        GIL on the simulator's grant chain (see :meth:`coalesce`). The cost: a simulator killed
        outright loses what waits (``wall_s`` at most, the last grants), as a crash always lost
        what was in flight; a restarted participant asks the recorder for its history seconds
        later, when it is long sent."""
        if bundles < 1 or max_bytes < 1 or not wall_s > 0:
            raise ValueError(f"hold_back({receiver!r}): bundles, max_bytes and wall_s must be positive")
        with self._hold_cv:
            self._hold_back[receiver] = (int(bundles), int(max_bytes), float(wall_s))
            self._hold_cv.notify()
        if self._hold_thread is None:
            self._hold_thread = threading.Thread(target=self._send_held_in_time, name=f"{self.name}-hold-back",
                                                 daemon=True)
            self._hold_thread.start()

    def _send_held_in_time(self) -> None:
        """The hold-back thread: what waits goes once the oldest has waited its ``wall_s`` (wall
        time decides when the held bundles go, never what they carry)."""
        with self._hold_cv:
            while not self._closing:
                now = time.monotonic()
                due = {dst: held.since + self._hold_back[dst][2] for dst, held in self._holding.items()}
                if not due:
                    self._hold_cv.wait()
                elif min(due.values()) > now:
                    self._hold_cv.wait(min(due.values()) - now)
                else:
                    self._send_held([dst for dst, t in due.items() if t <= now])

    def _send_held(self, receivers=None) -> None:
        """Send ``receivers`` (default: all) what waits for them (with ``_out_lock`` held); a
        failing put is told in one line (the recorder's count check then names what it lacks),
        never raised."""
        for dst in list(self._holding) if receivers is None else receivers:
            held = self._holding.pop(dst, None)
            if held is None or self._session is None:
                continue
            try:
                self._put_now(dst, held.sections)
            except Exception as exc:  # noqa: BLE001 - from the hold-back thread or close()
                print(f"epg {self.name}: the bundles held back for {dst} were not sent: {type(exc).__name__}: "
                      f"{exc}", file=sys.stderr, flush=True)

    def after_bundle(self, fn: Callable[[], None], plain: Callable[[], None] | None = None) -> None:
        """Call ``fn()`` on the receiving thread after each bundle's sections were delivered (a
        node then runs what they made ready, there, with no hand-over to another thread), and
        ``plain()`` after each sample on a plain key (those come on one thread per key, so the
        order across keys is lost: ``plain`` should only wake whoever runs the node)."""
        self._after_bundle.append(fn)
        if plain is not None:
            self._after_plain.append(plain)

    def on_refused(self, sink: Callable[[str, str, str, bytes], None]) -> None:
        """Also give each refusal to ``sink(kind, text, topic, payload)`` (the recorder logs it
        as a rejected record). The nodes are not told: what they deliver, and so the run's
        messages, stay those of the same run without the forgery."""
        self._refusal_sinks.append(sink)

    def _refuse(self, kind: str, text: str, topic: str, payload: bytes) -> None:
        n = self.refused.get(kind, 0) + 1
        self.refused[kind] = n
        if n == 1:
            print(f"epg {self.name}: {text} (further ones are counted)", file=sys.stderr, flush=True)
        for sink in self._refusal_sinks:
            sink(kind, text, topic, payload)

    def latest(self, key_expr: str) -> Callable[[], tuple[str, bytes] | None]:
        """A poll for the newest sample on ``key_expr``: ``poll()`` returns (topic, payload) of
        the newest sample not polled yet, or None. For displays only (a progress bar): zenoh
        keeps the newest sample alone (a ring channel of one), the ones before it are dropped.

        No Python thread per sample (zenoh's receiving thread only swaps the ring's slot): a
        callback costs the observer ~80 us of CPU per grant (7,816 on the default run), at the
        moment flight, ground and the recorder wake for the same grant."""
        bundled = self.bundles is not None
        sub = self._session.declare_subscriber(bundle.key("*", self.bundles) if bundled else key_expr,
                                               zenoh.handlers.RingChannel(1))
        self._subs.append(sub)

        def poll() -> tuple[str, bytes] | None:
            newest = None
            sample = sub.try_recv()
            while sample is not None:
                if not bundled:
                    newest = (str(sample.key_expr), sample.payload.to_bytes())
                else:  # the newest section on key_expr of the bundles drained
                    for topic, frame in self._sections(sample):
                        if key_matches(key_expr, topic):
                            newest = (topic, frame)
                sample = sub.try_recv()
            return newest
        return poll

    # ---------------------------------------------------------------- queries
    def serve(self, key_expr: str, answer: Callable[[str], bytes]) -> None:
        """Answer zenoh queries on ``key_expr`` with ``answer(key)`` (a failure is reported, never raised)."""
        def on_query(query) -> None:
            key = str(query.key_expr)
            try:
                query.reply(query.key_expr, answer(key), congestion_control=zenoh.CongestionControl.BLOCK)
            except Exception as exc:  # noqa: BLE001 - a transport callback never raises
                print(f"epg {self.name}: query on {key} failed: {type(exc).__name__}: {exc}", file=sys.stderr,
                      flush=True)

        self._subs.append(self._session.declare_queryable(key_expr, on_query))

    def query(self, key_expr: str, timeout_s: float) -> list[bytes]:
        """The payloads of every reply to a query on ``key_expr`` (none if nobody answers)."""
        out = []
        for reply in self._session.get(key_expr, timeout=timeout_s):
            if reply.ok is not None:
                out.append(reply.ok.payload.to_bytes())
        return out

    # ---------------------------------------------------------------- liveliness
    def announce(self) -> None:
        self._token = self._session.liveliness().declare_token(ALIVE.format(name=self.name))

    def watch_alive(self, on_death: Callable[[str], None] | None = None) -> None:
        if on_death:
            self._on_death.append(on_death)

        def on_sample(sample) -> None:
            who = str(sample.key_expr).rsplit("/", 1)[-1]
            with self._alive_cv:
                if sample.kind == zenoh.SampleKind.PUT:
                    self._alive.add(who)
                else:
                    self._alive.discard(who)
                    self._deaths[who] = self._deaths.get(who, 0) + 1
                    for cb in self._on_death:
                        cb(who)
                self._alive_cv.notify_all()

        self._alive_sub = self._session.liveliness().declare_subscriber(ALIVE.format(name="*"), on_sample,
                                                                        history=True)

    def alive(self) -> set[str]:
        with self._alive_cv:
            return set(self._alive)

    def put_gave_up(self) -> tuple[str, float] | None:
        """The first bundle put that waited the whole blocked-put bound (key, seconds), or None
        (:attr:`tools.runtime.stuck_put.PutWatch.overlong`)."""
        return self._put_watch.overlong

    def deaths(self) -> dict[str, int]:
        """How many times each name's liveliness token disappeared since :meth:`watch_alive`
        (a process that left, or whose link zenoh closed, even if it came back at once)."""
        with self._alive_cv:
            return dict(self._deaths)

    def wait_alive(self, names: set[str], timeout_s: float) -> set[str]:
        """Wait until every name has a liveliness token; returns the ones still missing."""
        with self._alive_cv:
            self._alive_cv.wait_for(lambda: names <= self._alive, timeout=timeout_s)
            return names - self._alive

    def close(self) -> None:
        if self._session is None:
            return
        with self._hold_cv:   # what is held back goes first (a run end already went)
            self._send_held()
            self._closing = True
            self._hold_cv.notify()
        for s in self._subs:
            s.undeclare()
        if self._bundle_sub is not None:
            self._bundle_sub.undeclare()
        if self._alive_sub is not None:
            self._alive_sub.undeclare()
        if self._token is not None:
            self._token.undeclare()
        self._session.close()
        self._session = None
        self._put_watch.close()
