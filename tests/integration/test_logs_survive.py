"""Logs survive (issue 9 item 3), with the real processes over zenoh and simulated time.

* junk from a rogue zenoh client (on epg/sim/clock, the uplink, an unknown topic) goes to
  ``epg/_rejected`` and the log keeps every published message;
* SIGINT / SIGTERM to ``epg run`` stops every child in order and the log is finished
  (it opens with its summary; the count check says the run was interrupted and nothing is missing);
* after SIGKILL of a child the log is finished (flight) or salvaged by ``epg recover`` (recorder).
"""
import json
import math
import os
import signal
import subprocess
import sys
import time

import pytest
from mcap.reader import make_reader

from interfaces import scenario
from tools.cli.runargs import free_port
from tools.runtime.mcap_io import REJECTED_TOPIC, iter_raw, read_metadata

EPOCH_NS = scenario.load(scenario.default_path()).epoch_ns
#: An insider: a client holding ground's bus credentials (the router refuses anyone without
#: credentials, and drops what a role may not put: tests/integration/test_bus_security.py). Its
#: put on the clock's own key the router drops; in its bundles the junk on ground's own topic
#: reaches the recorder (rejected: it does not decode), the sections on topics ground does not
#: own are refused by every receiver (the recorder logs them as rejected records).
ROGUE = r"""
import pathlib, sys, threading, time
from tools.runtime import credentials
from tools.runtime.zenoh_bus import ZenohBus
users = pathlib.Path(sys.argv[2]) / credentials.USERS_FILE
deadline = time.monotonic() + 120
while not users.exists() and time.monotonic() < deadline:
    time.sleep(0.05)
time.sleep(0.2)  # written by a hard link: complete once it exists
seen, n = threading.Event(), [0]
def on_clock(topic, payload):
    n[0] += 1
    if n[0] >= 2:
        seen.set()
with ZenohBus("ground", "client", int(sys.argv[1]), credentials.load(sys.argv[2]), bundles="ground") as bus:
    bus.subscribe("epg/sim/clock", on_clock)
    assert seen.wait(300), "no grants seen"
    valid = b'{"seq":0,"pub_ns":1717200000000000000,"t_ns":1717200000000000000}'
    for _ in range(3):
        bus._session.put("epg/sim/clock", b"\x00\xffjunk")  # not ground's key: the router drops it
        bus.publish("epg/sim/clock", b"\x00\xffjunk")      # in ground's bundle: not ground's topic, refused
        bus.publish("epg/ground/uplink", b"\x00\xffjunk")  # ground's own topic: reaches the recorder
        bus.publish("epg/evil/topic", valid)               # no one's topic: refused
    time.sleep(1.0)  # (a session closed at once may drop what is still queued to send)
print("sent", flush=True)
"""


def _start_run(tmp_path, days, port):
    return subprocess.Popen([sys.executable, "-m", "tools.cli", "run", "--days", str(days), "--out", str(tmp_path / "r"),
                             "--no-report", "--quiet", "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)


def _child_pids(port, cmd=None):
    pattern = f"tools.cli {cmd} .*--port {port}" if cmd else f"tools.cli (sim|flight|ground|record) .*--port {port}"
    out = subprocess.run(["pgrep", "-f", pattern], capture_output=True, text=True)
    return [int(p) for p in out.stdout.split()]


def _wait_for_grants(p, log, size=200_000):
    """Wait until the log holds ``size`` bytes (grants flow; a chunk is written per simulated hour)."""
    deadline = time.monotonic() + 300
    while not (log.exists() and log.stat().st_size > size) and time.monotonic() < deadline:
        if p.poll() is not None:
            pytest.fail(f"epg run ended early: {p.communicate()[1]}")
        time.sleep(0.1)
    assert p.poll() is None, "the run ended before the test could act"


def _signal_mid_run(tmp_path, sig, victim=None):
    """Start a 60-day ``epg run``, wait until grants flow, then send ``sig`` to its child ``victim``
    (sim, flight, ground, record) or, with None, to ``epg run`` itself. Returns the exit code, stderr,
    the port and the children's pids seen just before the signal."""
    port = free_port()
    p = _start_run(tmp_path, 60, port)
    try:
        _wait_for_grants(p, tmp_path / "r" / "log.mcap")
        children = _child_pids(port)
        if victim is None:
            p.send_signal(sig)
        else:
            os.kill(_child_pids(port, victim)[0], sig)
        _, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    return p.returncode, err, port, children


def _recover(log, out):
    """``epg info --recover LOG -o OUT``: every complete message of a log cut anywhere."""
    return subprocess.run([sys.executable, "-m", "tools.cli", "info", "--recover", str(log), "-o", str(out)],
                          capture_output=True, text=True)


def _check(path):
    return {k: json.loads(v) for k, v in read_metadata(str(path))["count_check"].items()}


def test_a_recorder_stopped_past_the_bound_ends_the_run_at_once_naming_it(tmp_path, monkeypatch):
    """SIGSTOP of the recorder (a disk that hangs, a debugger) for longer than the blocked-put
    bound: the simulator's put to it blocks, zenoh closes its link after the bound, and the run
    is aborted naming the recorder within seconds, whether its liveliness token is seen gone or
    gone and back (continued, it connects again). Before, once in a loaded run, the token came
    back between two checks and the run went on for weeks to end with messages missing."""
    monkeypatch.setenv("EPG_ZENOH_BLOCK_BOUND_S", "3")
    port = free_port()
    p = _start_run(tmp_path, 60, port)
    rec = None
    try:
        _wait_for_grants(p, tmp_path / "r" / "log.mcap")
        rec = _child_pids(port, "record")[0]
        os.kill(rec, signal.SIGSTOP)
        # stopped until the simulator aborts (the kernel's socket buffers grow and absorb a few
        # seconds of the run: a short stop may lose nothing, and the run goes on), 60 s at most
        sim_err, deadline = tmp_path / "r" / "sim.stderr.log", time.monotonic() + 60
        while time.monotonic() < deadline and not any(w in (sim_err.read_text(errors="replace") if sim_err.exists()
                                                             else "") for w in ("aborting the run", "transport is stuck")):
            time.sleep(0.2)
        os.kill(rec, signal.SIGCONT)
        _, err = p.communicate(timeout=120)
    finally:
        if rec is not None:
            try:
                os.kill(rec, signal.SIGCONT)
            except ProcessLookupError:
                pass
        if p.poll() is None:
            p.kill()
    assert p.returncode == 1, err
    if "the transport is stuck (zenoh issue #1876" in err:
        pytest.xfail("zenoh issue #1876: the simulator's put stuck; it ended in one line instead of hanging")
    headline = [line for line in err.splitlines() if "process failed" in line or "aborted the run" in line]
    assert headline and (headline[0].startswith("epg run: the simulator aborted the run: the recorder process")
                         or headline[0].startswith("epg run: the simulator aborted the run: a put to epg/sim/to/recorder")), err
    log = tmp_path / "r" / "log.mcap"
    if "recorder killed (did not stop)" in err:
        # still stopped when the run was stopped in order (a loaded machine aborts sooner): epg run
        # killed it, and every complete message is salvaged as after a SIGKILL
        r = _recover(log, tmp_path / "saved.mcap")
        assert r.returncode == 0 and "salvaged" in r.stdout, (r.stderr, err)
    else:
        check = _check(log)    # the recorder, continued, finished its log
        assert check["run_end_status"] in ("aborted", "interrupted"), (check, err)


def test_a_rogue_client_s_junk_is_rejected_and_every_message_kept(tmp_path):
    port = free_port()
    run = _start_run(tmp_path, 60, port)  # the rogue (its start-up ~1-3 s, more loaded) sends at its 2nd grant: 60 days (~10 s) leave it time
    rogue = subprocess.run([sys.executable, "-c", ROGUE, str(port), str(tmp_path / "r" / "credentials")],
                           capture_output=True, text=True, timeout=300)
    _, err = run.communicate(timeout=600)
    assert rogue.returncode == 0 and "sent" in rogue.stdout, rogue.stderr
    log = tmp_path / "r" / "log.mcap"
    check = _check(log)
    assert check["ok"] and check["differences"] == {}, err  # every published message recorded
    rejected = [json.loads(p) for t, p, _, _ in iter_raw(str(log), [REJECTED_TOPIC])]
    assert sorted({r["topic"] for r in rejected}) == ["epg/evil/topic", "epg/ground/uplink", "epg/sim/clock"]
    assert len(rejected) == 9 and sum(check["rejected"].values()) == 9
    forged = [r for r in rejected if r["topic"] != "epg/ground/uplink"]
    assert all(r["reason"].startswith("input_forged_section") for r in forged) and len(forged) == 6


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_to_epg_run_stops_every_child_and_finishes_the_log(tmp_path, sig):
    code, err, port, children = _signal_mid_run(tmp_path, sig)
    assert len(children) == 4
    assert code == 128 + sig, err
    assert f"interrupted by {signal.Signals(sig).name}" in err and "stopped in order: sim" in err
    assert _child_pids(port) == [], "children left running"
    log = tmp_path / "r" / "log.mcap"
    with open(log, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and summary.statistics.message_count > 1000
    check = _check(log)
    assert check["run_end_status"] == "interrupted" and check["ok"], check
    info = subprocess.run([sys.executable, "-m", "tools.cli", "info", str(log)], capture_output=True, text=True)
    assert info.returncode == 0 and "run         interrupted" in info.stdout


@pytest.mark.parametrize("victim", ["flight", "sim"])
def test_sigkill_of_another_child_leaves_a_finished_log(tmp_path, victim):
    code, err, port, _ = _signal_mid_run(tmp_path, signal.SIGKILL, victim)
    assert code == 1 and f"{victim} process failed (killed by SIGKILL)" in err, err
    assert _child_pids(port) == []
    check = _check(tmp_path / "r" / "log.mcap")
    if victim == "flight":  # the simulator ends the run and says why
        assert check["run_end_status"] == "aborted" and "flight" in check["run_end_reason"]
        # nothing counted is missing (ground's answer to the last grant may be recorded beyond the counts)
        assert all(d["recorded"] >= d["published"] for d in check["differences"].values()), check["differences"]
        assert "LOST" not in err      # ...and messages sent after the last count report are no loss
    else:  # no RunEnd: the recorder says it saw the simulator go
        assert check["run_end_status"] == "interrupted" and "sim" in check["run_end_reason"]
    assert check["recorded"]["epg/sim/clock"] > 10


def test_sigterm_of_the_recorder_alone_finishes_its_log(tmp_path):
    code, err, port, _ = _signal_mid_run(tmp_path, signal.SIGTERM, "record")
    assert code == 1 and "recorder process failed" in err
    check = _check(tmp_path / "r" / "log.mcap")
    assert check["run_end_status"] == "interrupted" and "SIGTERM" in check["run_end_reason"]
    assert check["recorded"]["epg/sim/clock"] > 10


def test_after_sigkill_of_the_recorder_epg_recover_salvages_the_log(tmp_path):
    code, err, port, _ = _signal_mid_run(tmp_path, signal.SIGKILL, "record")
    assert code == 1 and "recorder process failed (killed by SIGKILL)" in err
    log = tmp_path / "r" / "log.mcap"
    bare = subprocess.run([sys.executable, "-m", "tools.cli", "info", str(log)], capture_output=True, text=True)
    assert bare.returncode == 2 and "--recover" in bare.stderr
    assert "not a readable MCAP file ()" not in bare.stderr    # the reader's error is named (EndOfFile has no text)
    assert len(bare.stderr.strip().splitlines()) == 1
    out = tmp_path / "saved.mcap"
    r = _recover(log, out)
    assert r.returncode == 0, r.stderr
    n = int(r.stdout.split("salvaged ")[1].split()[0])
    assert n > 1000 and f"messages    {n}" in r.stdout
    # Every topic's messages are complete from seq 0 on: nothing in the middle is lost.
    seqs: dict[str, list[int]] = {}
    for topic, payload, log_ns, pub_ns in iter_raw(str(out)):
        assert pub_ns <= log_ns
        seqs.setdefault(topic, []).append(json.loads(payload)["seq"])
    for topic, s in seqs.items():
        assert sorted(s) == list(range(len(s))), topic
    assert sum(map(len, seqs.values())) == n
    # ... and they are every message delivered up to the last salvaged grant: an in-process run of
    # the same scenario (a day longer) has as many, topic by topic, up to that log time.
    last = max(log_ns for _, _, log_ns, _ in iter_raw(str(out)))
    days = math.ceil((last - EPOCH_NS) / 86400e9) + 1
    ref = subprocess.run([sys.executable, "-m", "tools.cli", "run", "--days", str(days), "--in-process", "--out",
                          str(tmp_path / "ref"), "--no-report", "--quiet"], capture_output=True, text=True, cwd=tmp_path)
    assert ref.returncode == 0, ref.stderr
    # (Strictly before that time: a delta cycle may have a second batch at the same time.)
    def before(path):
        counts: dict[str, int] = {}
        for topic, _, log_ns, _ in iter_raw(str(path)):
            if log_ns < last:
                counts[topic] = counts.get(topic, 0) + 1
        return counts

    assert before(out) == before(tmp_path / "ref" / "log.mcap")


SLOW = r"""
import collections, os, pathlib, signal, sys, time
from tools.runtime import credentials
from tools.runtime.zenoh_bus import ZenohBus
users = pathlib.Path(sys.argv[3]) / credentials.USERS_FILE
deadline = time.monotonic() + 120
while not users.exists() and time.monotonic() < deadline:
    time.sleep(0.02)
time.sleep(0.1)
n = collections.Counter()
def on_any(topic, payload):
    n[topic] += 1
    time.sleep(0.05)  # 50 ms per message: far slower than the run publishes
def told(*_):  # SIGTERM: say what it was sent (by key), at once
    print("received", dict(n), flush=True)
    os._exit(0)
signal.signal(signal.SIGTERM, told)
# argv[4]: the name it logs in as: "slow" an observer, "recorder" an insider with the recorder's password
with ZenohBus(sys.argv[4], "client", int(sys.argv[1]), credentials.load(sys.argv[3])) as bus:
    bus.subscribe("epg/**", on_any)
    print("subscribed after", round(time.monotonic() - deadline + 120, 2), "s", flush=True)
    time.sleep(float(sys.argv[2]))
print("received", dict(n), flush=True)
"""


def _run_beside_a_slow_subscriber(tmp_path, login):
    """A 30-day run (blocked-put bound 3 s) with a client taking every message it is sent at
    50 ms each; (run, its wall time, what the client printed)."""
    port = free_port()
    env = dict(os.environ, EPG_ZENOH_BLOCK_BOUND_S="3")
    slow = subprocess.Popen([sys.executable, "-c", SLOW, str(port), "150", str(tmp_path / "r" / "credentials"), login],
                            stdout=subprocess.PIPE, text=True, cwd=tmp_path, env=env)
    # if epg run hangs, the timeout kills it and its four processes (each in a session of its own,
    # found by the port): subprocess.run's timeout killed epg run alone and left them running
    cmd = [sys.executable, "-m", "tools.cli", "run", "--days", "30", "--out", str(tmp_path / "r"), "--no-report",
           "--quiet", "--port", str(port)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path, env=env)
    try:
        t0 = time.monotonic()
        try:
            out, err = proc.communicate(timeout=300)
        except subprocess.TimeoutExpired:
            proc.kill()
            subprocess.run(["pkill", "-9", "-f", f"tools.cli .*--port {port}( |$)"], check=False)
            out, err = proc.communicate()
            pytest.fail(f"epg run hung for 300 s against the slow subscriber: {err[-2000:]}")
        run = subprocess.CompletedProcess(cmd, proc.returncode, out, err)
        wall = time.monotonic() - t0
    finally:
        slow.terminate()
        try:
            seen = slow.communicate(timeout=20)[0]
        except subprocess.TimeoutExpired:
            slow.kill()
            seen = slow.communicate()[0]
    return run, wall, seen


def test_a_slow_observer_cannot_hold_the_run_it_is_sent_the_progress_feed_alone(tmp_path):
    """Before, an observer taking 50 ms a message stalled this run at every blocked put (and,
    its link closed by the bound and connecting again, once in ~10 loaded runs left the
    simulator's put stuck inside zenoh for good: zenoh issue #1876). The access control now
    sends an observer none of the run's own bundles (tools.runtime.credentials)."""
    run, wall, seen = _run_beside_a_slow_subscriber(tmp_path, "slow")
    assert run.returncode == 0, run.stderr
    assert "stalled" not in run.stderr, run.stderr
    got = eval(seen.split("received ", 1)[1])     # {key: count} of what it was sent
    assert set(got) == {"epg/sim/to/watch"} and got["epg/sim/to/watch"] < 200, got
    assert _check(tmp_path / "r" / "log.mcap")["ok"]


def test_a_slow_insider_holds_the_run_no_longer_than_the_bound_then_ends_it_in_one_line(tmp_path):
    """A subscriber with the recorder's own password (it is sent everything) too slow to keep
    up: without the bound (zenoh's blocked puts waiting 10 min) such a subscriber held a 6-day
    run for good. Now a blocked put holds the run at most the bound (3 s here); one that waited
    it out means zenoh gave up on a subscriber (dropped the message for it or closed its link),
    so the simulator aborts the run naming the put (somebody lost what was sent), and the log
    opens. Should zenoh's put stay stuck instead (zenoh issue #1876), the simulator ends in one
    line (tools.runtime.stuck_put): the run fails either way, and never hangs."""
    run, wall, seen = _run_beside_a_slow_subscriber(tmp_path, "recorder")
    assert run.returncode == 1, run.stderr
    assert wall < 150, wall
    log = tmp_path / "r" / "log.mcap"
    if "the transport is stuck (zenoh issue #1876" in run.stderr:
        check = _recover(log, tmp_path / "saved.mcap")
        assert check.returncode == 0, check.stderr
        pytest.xfail("zenoh issue #1876: the simulator's put stuck; it ended in one line instead of hanging")
    assert "stalled: no grant for" in run.stderr, run.stderr
    headline = [line for line in run.stderr.splitlines() if "process failed" in line or "aborted the run" in line]
    assert headline and headline[0].startswith("epg run: the simulator aborted the run: a put to epg/sim/to/"), \
        run.stderr
    assert "the blocked-put bound" in headline[0]
    try:   # (the recorder closes on epg run's SIGTERM: processes.drain_counted)
        check = _check(log)
    except Exception as exc:  # noqa: BLE001 - say what epg run said about its processes
        pytest.fail(f"the log does not open ({exc!r}); epg run said: {run.stderr[-3000:]}")
    assert check["run_end_status"] == "aborted"
