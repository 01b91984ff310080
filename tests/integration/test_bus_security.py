"""Only the owner publishes: a rogue zenoh client against a real run (four processes, faked time).

While a SIL run of `short_setup` goes on over zenoh (`epg sim/flight/ground/record` sharing
one `--credentials` directory), a rogue tries to connect without credentials
and with a wrong password (refused: the session does not open), then logs in with every
*other* process's credentials (as a same-user attacker could read them)
and sends valid, well-formed forgeries: a thrust command (burn 999, 900 s), a cancel of burn 1, a chaser GNSS
fix, a clock grant at the end time, a run end, and a provisional grant for flight that any
answer would meet (``tools.runtime.node``), before the first grant and during the run; as an observer it declares the components' liveliness tokens. Each forgery goes out three
ways: on its topic's own key and in a bundle under its owner's key (:mod:`interfaces.bundle`),
which the router refuses, and in a bundle under the rogue's own key, which the router lets
flight and ground send and every receiver refuses section by section. No forgery may reach a
subscriber (a witness on the progress feed sees none, the log holds none but the
recorder's rejected records of them), and the run must finish exactly as the same run in one
process.
"""
import json
import subprocess
import sys
import threading
import time

import pytest

from interfaces import bundle, codec, topics
from interfaces.messages import ClockGrantMsg, GnssFixMsg, RunEndMsg, ThrustCancelMsg, ThrustCommandMsg
from interfaces.scenario import load, resolve
from tools.cli.runargs import free_port
from tools.runtime import credentials
from tools.runtime.mcap_io import REJECTED_TOPIC, iter_raw, read_metadata
from tools.runtime.zenoh_bus import BusRefused, ZenohBus

DAYS = 1.0
MARK = 999_999


def _forgeries(t_ns: int, end_ns: int) -> dict[str, bytes]:
    thrust = ThrustCommandMsg(t_ns=t_ns, burn_id=MARK, start_ns=t_ns, stop_ns=t_ns + 900 * 10**9, axis="R", sign=1,
                              thrust_n=0.006, block="u_cor")
    fix = GnssFixMsg(t_ns=t_ns, spacecraft="chaser", r_gcrf_m=(7.0e6, 1.0, 2.0), v_gcrf_m_s=(0.0, 7.5e3, 1.0),
                     sigma_pos_m=float(MARK), sigma_vel_m_s=0.05)
    grant = ClockGrantMsg(t_ns=end_ns, step=MARK, epoch_ns=t_ns, end_ns=end_ns, published={}, participants=["flight", "ground"])
    end = RunEndMsg(t_ns=t_ns, status="completed", reason=f"forged {MARK}", published={}, steps=MARK)
    # withdraw the run's first firing (burn ids count from 1): a denial of the thruster
    cancel = ThrustCancelMsg(t_ns=t_ns, burn_id=1, reason=f"forged {MARK}")
    # a provisional grant (tools.runtime.node) that any answer would meet, with a forged fix
    cond = b'{"step":%d,"after":0,"next_min_ns":0,"next_max_ns":-1,"quiet":{}}' % MARK
    provisional = bundle.pack([(topics.PROVISIONAL.format(participant="flight"), cond),
                               (topics.GNSS["chaser"], codec.encode(fix, 10**6, t_ns)),
                               (topics.CLOCK, codec.encode(grant, 0, t_ns))])
    return {topics.THRUST: codec.encode(thrust, 0, t_ns), topics.GNSS["chaser"]: codec.encode(fix, 10**6, t_ns),
            topics.CLOCK: codec.encode(grant, 0, t_ns), topics.RUN_END: codec.encode(end, 0, t_ns),
            topics.THRUST_CANCEL: codec.encode(cancel, 0, t_ns),
            topics.PROVISIONAL.format(participant="flight"): provisional}


def _connect(name, port, creds, timeout_s=20.0, bundles=None):
    return ZenohBus(name, "client", port, creds, connect_timeout_s=timeout_s, bundles=bundles)


def _start_sim(base):
    """Credentials in ``base`` and the simulator of a ``short_setup`` run over zenoh (DAYS days, a free
    port) started with them; returns the port, the scenario, the credentials, the arguments common to
    the four commands and {"sim": process}."""
    port = free_port()
    creds = credentials.create(base / "credentials")
    common = ["short_setup", "--days", repr(DAYS), "--port", str(port), "--credentials", str(creds.directory)]
    sim = subprocess.Popen([sys.executable, "-m", "tools.cli", "sim", *common], stderr=subprocess.PIPE,
                           text=True, cwd=base)
    return port, load(resolve("short_setup")).with_overrides(days=DAYS), creds, common, {"sim": sim}


def _start_the_others(procs, common, base):
    """Start the recorder (to ``base/log.mcap``), flight and ground of the run whose simulator is procs["sim"]."""
    exe = [sys.executable, "-m", "tools.cli"]
    procs["recorder"] = subprocess.Popen(exe + ["record", *common, "--out", str(base / "log.mcap")],
                                         stderr=subprocess.PIPE, text=True, cwd=base)
    for name in ("flight", "ground"):
        procs[name] = subprocess.Popen(exe + [name, *common], stderr=subprocess.PIPE, text=True, cwd=base)


def _finished(procs) -> dict:
    """Each process's stderr once it has ended (10 minutes at most each)."""
    return {name: p.communicate(timeout=600)[1] for name, p in procs.items()}


def _kill_left(procs) -> None:
    for p in procs.values():
        if p.poll() is None:
            p.kill()
            p.communicate()


@pytest.fixture(scope="module")
def attacked_run(tmp_path_factory):
    """The standalone processes of a SIL run sharing one credentials directory (--credentials)."""
    base = tmp_path_factory.mktemp("rogue")
    port, sc, creds, common, procs = _start_sim(base)
    tried: dict[str, int] = {}
    forged_alive: set[str] = set()
    genuine_alive: set[str] = set()
    refused: dict[str, bool] = {}
    seen_forged: list[tuple[str, bytes]] = []
    bundle_keys: set[str] = set()
    try:
        first_grant = threading.Event()
        with _connect("rogue-witness", port, creds, timeout_s=120.0, bundles="watch") as witness:
            def on(topic, payload):
                if str(MARK).encode() in payload:
                    seen_forged.append((topic, payload))
                if topic == topics.CLOCK:
                    first_grant.set()

            witness.subscribe(topics.ROOT, on)
            # An observer is sent the progress feed, never the bundles of the run's components
            # (tools.runtime.credentials: a slow observer must not hold the run).
            raw = witness._session.declare_subscriber(bundle.key("*", "*"), lambda s: bundle_keys.add(str(s.key_expr)))
            # No credentials, a wrong password, a password of another role: the session does not open.
            for label, who, c in (("no credentials", "flight", None),
                                  ("wrong password", "flight", credentials.Credentials(creds.directory,
                                                                                      {"flight": "00" * 32})),
                                  ("ground's password as flight", "flight", credentials.Credentials(
                                      creds.directory, {"flight": creds.password("ground")}))):
                try:
                    _connect(who, port, c, timeout_s=5.0).close()
                    refused[label] = False
                except BusRefused:
                    refused[label] = True
            forged = _forgeries(sc.epoch_ns, sc.end_ns)
            # Every identity but the owner's, for every forged topic (sim is the router: no client has it).
            # Each sends bundles as itself (interfaces.bundle: the router lets flight and ground put
            # there, the receivers refuse sections on topics the sender does not own), bundles
            # under the owner's key and the bare topic keys (the router refuses both puts).
            sessions = {name: _connect(name, port, creds, bundles=name if name in ("flight", "ground") else "recorder")
                        for name in ("flight", "ground", "recorder", "rogue")}
            witness.watch_alive()
            tokens = [sessions["rogue"]._session.liveliness().declare_token(f"epg/alive/{n}")
                      for n in ("sim", "flight", "ground", "recorder")]
            time.sleep(1.0)
            forged_alive = witness.alive()
            for tok in tokens:
                tok.undeclare()
            try:
                for round_ in ("before the run", "during the run"):
                    if round_ == "during the run":
                        _start_the_others(procs, common, base)
                        assert first_grant.wait(180), "the run never started"
                        genuine_alive = witness.alive()
                    for name, bus in sessions.items():
                        for topic, payload in forged.items():
                            if topic in (topics.THRUST, topics.THRUST_CANCEL) and name == "flight":
                                continue  # flight owns it: not a forgery
                            for _ in range(5):
                                bus.publish(topic, payload)
                                for dst in bundle.RECEIVERS:
                                    bus._session.put(bundle.key(credentials.owner_of(topic), dst),
                                                     bundle.pack([(topic, payload)]))
                                bus._session.put(topic, payload)
                                tried[topic] = tried.get(topic, 0) + 1
                    time.sleep(0.5)
            finally:
                for bus in sessions.values():
                    bus.close()
            errs = _finished(procs)
            raw.undeclare()
    finally:
        _kill_left(procs)
    return {"codes": {n: p.returncode for n, p in procs.items()}, "err": errs, "log": base / "log.mcap",
            "tried": tried, "refused": refused, "seen": seen_forged, "scenario": sc, "forged_alive": forged_alive,
            "genuine_alive": genuine_alive, "observer_bundle_keys": bundle_keys}


def test_a_client_without_the_right_credentials_cannot_open_a_session(attacked_run):
    assert attacked_run["refused"] == {"no credentials": True, "wrong password": True,
                                       "ground's password as flight": True}


def test_an_observer_is_sent_the_progress_feed_and_none_of_the_runs_own_bundles(attacked_run):
    assert bundle.key("sim", "watch") in attacked_run["observer_bundle_keys"]
    assert attacked_run["observer_bundle_keys"] <= {bundle.key(src, "watch") for src in ("sim", "flight", "ground", "rogue")}


def test_an_observer_cannot_pass_for_a_component_on_the_liveliness_keys(attacked_run):
    assert attacked_run["forged_alive"] == set()
    assert {"sim", "flight", "ground", "recorder"} <= attacked_run["genuine_alive"]  # the watch works


def test_no_forged_message_reaches_any_subscriber_and_the_run_completes(attacked_run):
    r = attacked_run
    print("\nforged messages tried per topic:", json.dumps(r["tried"]), "accepted:", len(r["seen"]))
    assert r["codes"] == {"sim": 0, "recorder": 0, "flight": 0, "ground": 0}, r["err"]
    assert set(r["tried"]) == {topics.THRUST, topics.GNSS["chaser"], topics.CLOCK, topics.RUN_END,
                               topics.THRUST_CANCEL, topics.PROVISIONAL.format(participant="flight")}
    assert r["seen"] == []
    logged = [t for t, p, _, _ in iter_raw(str(r["log"])) if str(MARK).encode() in p and t != REJECTED_TOPIC]
    assert logged == []
    check = {k: json.loads(v) for k, v in read_metadata(str(r["log"]))["count_check"].items()}
    assert check["ok"] is True


def test_the_attacked_run_equals_the_same_run_in_one_process(attacked_run, tmp_path):
    from tools.runtime.inprocess import run_in_process

    run_in_process(attacked_run["scenario"], tmp_path)

    def ordered(path):
        msgs = [(log, topic, json.loads(data)["seq"], data) for topic, data, log, _ in iter_raw(str(path))
                if topic != REJECTED_TOPIC]
        return sorted(msgs, key=lambda m: m[:3])

    # The recorder logged the forged sections it was sent as rejected records (not messages).
    rejected = [json.loads(p) for t, p, _, _ in iter_raw(str(attacked_run["log"])) if t == REJECTED_TOPIC]
    assert {r["topic"] for r in rejected} == set(attacked_run["tried"])
    assert all(r["reason"].startswith("input_forged_section") for r in rejected)
    z, i = ordered(attacked_run["log"]), ordered(tmp_path / "log.mcap")
    assert len(z) == len(i) > 100
    assert z == i


@pytest.fixture(scope="module")
def insider_run(tmp_path_factory):
    """Flight's own credentials in a rogue's hands: the router lets it publish on flight's topics,
    so the simulator itself must refuse what does not fit."""
    base = tmp_path_factory.mktemp("insider")
    port, sc, creds, common, procs = _start_sim(base)
    t = sc.epoch_ns
    thrust = ThrustCommandMsg(t_ns=t, burn_id=MARK, start_ns=t, stop_ns=t + 900 * 10**9, axis="R", sign=1,
                              thrust_n=0.006, block="u_cor")
    from interfaces.messages import TimeRequestMsg

    bad = [(topics.THRUST, b'{"seq":0,"pub_ns":%d,"t_ns":%d,"burn_id":"x"}' % (t, t)),  # does not decode
           (topics.THRUST, codec.encode(thrust, 10**6, t)),  # seq far ahead
           (topics.TIME_REQUEST["flight"], codec.encode(TimeRequestMsg(t, "flight", MARK, -1, 0, {}), 0, t))]
    try:
        with _connect("flight", port, creds, timeout_s=120.0, bundles="flight") as rogue, \
                _connect("rogue-witness", port, creds, bundles="watch") as witness:
            started = threading.Event()
            witness.subscribe(topics.CLOCK, lambda topic, payload: started.set())
            _start_the_others(procs, common, base)
            assert started.wait(180), "the run never started"
            for topic, payload in bad:
                rogue.publish(topic, payload)
            for dst in ("sim", "recorder"):  # bundles that do not parse: refused whole
                rogue._session.put(bundle.key("flight", dst), b"\x00\xff not a bundle")
            errs = _finished(procs)
    finally:
        _kill_left(procs)
    return {"codes": {n: p.returncode for n, p in procs.items()}, "err": errs, "log": base / "log.mcap",
            "scenario": sc}


def test_the_simulator_refuses_an_insiders_bad_messages_with_events_and_the_count_check_names_the_sender(
        insider_run, tmp_path):
    from tools.runtime.inprocess import run_in_process

    r = insider_run
    assert r["codes"] == {"sim": 0, "flight": 0, "ground": 0, "recorder": 1}, r["err"]
    assert "flight published" in r["err"]["recorder"] and "epg/flight/thrust" in r["err"]["recorder"]
    events = [json.loads(p)["event_id"] for t, p, _, _ in iter_raw(str(r["log"])) if t == "epg/sim/event"]
    assert {"input_undecodable", "input_seq_far_ahead", "request_refused"} <= set(events)
    rejected = [json.loads(p) for t, p, _, _ in iter_raw(str(r["log"])) if t == REJECTED_TOPIC]
    # (the one sent to the simulator too: it relays every participant bundle to the recorder as it came)
    assert sorted(x["topic"] for x in rejected if x["reason"].startswith("input_bad_bundle")) == [
        "epg/flight/to/recorder", "epg/flight/to/sim"]
    assert "epg sim: bundle on epg/flight/to/sim refused: no header line" in r["err"]["sim"]
    run_in_process(r["scenario"], tmp_path)
    firings = [[p for t, p, _, _ in iter_raw(str(path)) if t == topics.THRUSTER] for path in (r["log"],
                                                                                              tmp_path / "log.mcap")]
    assert firings[0] == firings[1] and len(firings[0]) > 0
