"""Restart: a killed flight or ground process is started again and the run goes on
(real processes, faked time).

`epg sim --rejoin-timeout` holds the clock while the participant is gone; the new process
asks the recorder for the run's history, re-lives every answered grant (deterministic
component, same seeded generator), and answers from the first grant it had not. The run
must complete with every message counted, the log must show the loss and the restart, and
the firings must be the same as in the same run without a crash (in one process).
"""
import json
import os
import signal
import subprocess
import sys
import threading

import pytest

from interfaces import codec, topics
from interfaces.scenario import load, resolve
from tools.cli.runargs import free_port
from tools.runtime import credentials
from tools.runtime.mcap_io import iter_raw, read_metadata
from tools.runtime.zenoh_bus import ZenohBus

DAYS = 2.0
KILL_AT_STEP = 40


def _restarted_run(base, victim):
    port = free_port()
    creds = credentials.create(base / "credentials")
    common = ["short_setup", "--days", repr(DAYS), "--port", str(port), "--credentials", str(creds.directory)]
    exe = [sys.executable, "-m", "tools.cli"]

    def start(name, *extra):
        cmd = exe + (["record", *common, "--out", str(base / "log.mcap"), "--history"] if name == "recorder" else [name, *common])
        return subprocess.Popen(cmd + list(extra), stderr=subprocess.PIPE, text=True, cwd=base)

    procs = {"sim": start("sim", "--rejoin-timeout", "120")}
    killed = None
    errs = {}
    try:
        reached = threading.Event()
        with ZenohBus("test-watch", "client", port, creds, connect_timeout_s=120.0, bundles="watch") as watch:
            watch.subscribe(topics.CLOCK, lambda t, p: reached.set()
                            if codec.decode(t, p)[0].step >= KILL_AT_STEP else None)
            for name in ("recorder", "flight", "ground"):
                procs[name] = start(name)
            assert reached.wait(300), "the run never reached the kill step"
            os.kill(procs[victim].pid, signal.SIGKILL)
            killed = procs[victim]
            killed.communicate(timeout=30)
            procs[victim] = start(victim)
            for name, p in procs.items():
                errs[name] = p.communicate(timeout=600)[1]
    finally:
        for p in [*procs.values(), *([killed] if killed else [])]:
            if p.poll() is None:
                p.kill()
                p.communicate()
    return {n: p.returncode for n, p in procs.items()}, errs, killed.returncode


@pytest.mark.parametrize("victim", ["flight", "ground"])
def test_a_killed_participant_restarts_and_the_run_has_the_same_firings(tmp_path, victim):
    from tools.runtime.inprocess import run_in_process

    codes, errs, killed_code = _restarted_run(tmp_path, victim)
    assert killed_code == -signal.SIGKILL
    assert codes == {"sim": 0, "recorder": 0, "flight": 0, "ground": 0}, errs
    assert "holding the clock" in errs["sim"] and "is back" in errs["sim"]
    assert "rejoining a run in progress" in errs[victim]
    log = tmp_path / "log.mcap"
    check = {k: json.loads(v) for k, v in read_metadata(str(log))["count_check"].items()}
    assert check["ok"] is True, check["differences"]
    msgs = [(t, json.loads(p)) for t, p, _, _ in iter_raw(str(log))]
    sim_events = [m["event_id"] for t, m in msgs if t == "epg/sim/event"]
    assert "participant_gone" in sim_events and "participant_back" in sim_events
    assert any(m["event_id"] == "restarted" for t, m in msgs if t == f"epg/{victim}/event")
    sc = load(resolve("short_setup")).with_overrides(days=DAYS)
    run_in_process(sc, tmp_path / "inproc")
    firings = [[p for t, p, _, _ in iter_raw(str(path)) if t == topics.THRUSTER]
               for path in (log, tmp_path / "inproc" / "log.mcap")]
    assert firings[0] == firings[1] and len(firings[0]) > 0
    # Everything but the events telling of the crash (and their counts) is the run without
    # one, message for message.
    crash = {"epg/sim/event", f"epg/{victim}/event"}

    def same(path):
        out = []
        for t, p, _, _ in iter_raw(str(path)):
            if t in crash:
                continue
            m = json.loads(p)
            for counts in ("published", "sent_total"):
                if counts in m:
                    m[counts] = {k: v for k, v in m[counts].items() if k not in crash}
            out.append((t, json.dumps(m, sort_keys=True)))
        return sorted(out)

    z, i = same(log), same(tmp_path / "inproc" / "log.mcap")
    assert len(z) == len(i) > 1000
    assert z == i
