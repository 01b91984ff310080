"""tools.runtime.replay and `epg replay`: lockstep re-verification of flight and ground, and republishing on zenoh."""
import json
import pathlib
import subprocess
import sys
import threading

import pytest

from interfaces import topics
from interfaces.scenario import default_path, load
from interfaces.timeutil import NS_PER_DAY
from tools.runtime import replay
from tools.cli import main
from tools.runtime.mcap_io import McapLogWriter, iter_raw, read_metadata
from tools.cli.runargs import free_port

KEY_HEX = "5e" * 32  # test key: the runs below are signed with it, it never lands in the log


@pytest.fixture(scope="module")
def key_env():
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("EPG_UPLINK_KEY", KEY_HEX)
        yield


@pytest.fixture(scope="module")
def log(tmp_path_factory, key_env) -> str:
    from tools.runtime.inprocess import run_in_process

    sc = load(default_path()).with_overrides(days=1.0)
    out = tmp_path_factory.mktemp("replay")
    facts = run_in_process(sc, out, ["pytest"])
    assert facts["count_check"]["ok"]
    return str(out / "log.mcap")


def _altered_copy(src: str, dst: pathlib.Path, topic: str, index: int) -> str:
    """Copy of the log with message ``index`` of ``topic`` moved by 500 m along x."""
    meta = read_metadata(src)
    w = McapLogWriter(str(dst), meta.get("manifest"))
    n = 0
    for t, payload, _, _ in iter_raw(src):
        if t == topic:
            if n == index:
                d = json.loads(payload)
                d["r_gcrf_m"][0] += 500.0
                payload = json.dumps(d, separators=(",", ":")).encode()
            n += 1
        w.write(t, payload)
    w.close()
    return str(dst)


@pytest.mark.parametrize("name", ["flight", "ground"])
def test_verify_passes_on_an_unaltered_log(log, name):
    r = replay.verify(log, name)
    assert r.ok, r.difference.describe()
    assert r.grants > 10 and r.inputs > 100 and r.outputs_new == r.outputs_recorded > 0


def test_cli_verify_exit_codes(log, capsys):
    assert main(["replay", "--verify", log]) == 0
    assert capsys.readouterr().out.count("identical") == 2


def test_an_altered_gnss_fix_gives_a_clear_first_difference(log, tmp_path, capsys):
    # The first chaser fix a ground contact downlinks: moves that contact's mean-element estimate.
    bad = _altered_copy(log, tmp_path / "bad.mcap", topics.GNSS["chaser"], 3)
    r = replay.verify(bad, "ground")
    assert not r.ok
    d = r.difference
    assert d.topic == "epg/ground/estimate/chaser" and d.seq == 0
    assert d.recorded != d.new
    assert main(["replay", "--verify", bad, "--component", "ground"]) == 1
    out = capsys.readouterr().out
    assert "first difference" in out and "epg/ground/estimate/chaser seq 0 at 2024-06-01T" in out
    assert f"field {d.field}: recorded" in out


def test_the_flight_sees_an_altered_uplinked_frame(log, tmp_path):
    # Alter the frame itself: the flight rejects it (bad MAC) where it accepted it in the run.
    meta = read_metadata(log)
    dst = tmp_path / "frame.mcap"
    w = McapLogWriter(str(dst), meta.get("manifest"))
    done = False
    for t, payload, _, _ in iter_raw(log):
        if t == topics.UPLINK and not done:
            d = json.loads(payload)
            h = d["frame_hex"]
            d["frame_hex"] = h[:-2] + ("00" if h[-2:] != "00" else "01")
            payload = json.dumps(d, separators=(",", ":")).encode()
            done = True
        w.write(t, payload)
    w.close()
    assert done
    r = replay.verify(str(dst), "flight")
    assert not r.ok
    assert r.difference.topic.startswith("epg/flight/")


def test_a_missing_or_wrong_key_is_reported_not_a_difference(log, monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("EPG_UPLINK_KEY", "a1" * 32)
    with pytest.raises(replay.KeyUnavailable, match="not the recording's"):
        replay.verify(log, "flight")
    assert main(["replay", "--verify", log, "--component", "flight"]) == 2
    monkeypatch.delenv("EPG_UPLINK_KEY")
    monkeypatch.setenv("HOME", str(tmp_path))  # no key file either
    with pytest.raises(replay.KeyUnavailable, match="never in the log"):
        replay.verify(log, "ground")
    assert not (tmp_path / ".config").exists()  # verify never creates a key file


def test_time_specs():
    e = 1717200000000000000
    assert replay.parse_time("+2d", e) == e + 2 * NS_PER_DAY
    assert replay.parse_time("+3h", e) == e + 3 * 3600 * 10**9
    assert replay.parse_time("+1.5d", e) == e + 3 * NS_PER_DAY // 2
    assert replay.parse_time("2024-06-02T00:00:00Z", e) == e + NS_PER_DAY
    assert replay.parse_time(None, e) is None
    with pytest.raises(ValueError, match="offset like"):
        replay.parse_time("tomorrow", e)


def test_selection_keeps_simulated_time_order_and_filters(log):
    e = int(read_metadata(log)["manifest"]["epoch_ns"])
    msgs = list(replay.selected(log, ["epg/sim/gnss/*"], e + NS_PER_DAY // 4, e + NS_PER_DAY // 2))
    assert msgs and all(t.startswith("epg/sim/gnss/") for t, _, _ in msgs)
    times = [ns for _, _, ns in msgs]
    assert times == sorted(times) and times[0] >= e + NS_PER_DAY // 4 and times[-1] <= e + NS_PER_DAY // 2


def test_pacing_follows_the_rate_with_an_injected_clock():
    now = [0.0]
    slept = []

    def sleep(s):
        slept.append(s)
        now[0] += s

    msgs = [("epg/sim/clock", b"x", 0), ("epg/sim/relative", b"y", 10 * 10**9), ("epg/sim/clock", b"z", 20 * 10**9)]
    st = replay.republish(msgs, lambda t, p: None, rate=10.0, clock=lambda: now[0], sleep=sleep)
    assert st.messages == 3 and st.grants == 2
    assert sum(slept) == pytest.approx(2.0)


def test_fast_replay_drives_a_live_zenoh_subscriber_with_every_message_in_order(log, tmp_path):
    from tools.runtime import credentials
    from tools.runtime.zenoh_bus import ZenohBus

    port = free_port()
    creds = credentials.create(tmp_path / "credentials")
    expected = [(t, p) for t, p, _, _ in iter_raw(log)]
    proc = subprocess.Popen([sys.executable, "-m", "tools.cli", "replay", log, "--fast", "--port", str(port),
                             "--wait-for", "pytest-sub", "--quiet", "--credentials", str(creds.directory)],
                            stderr=subprocess.PIPE, text=True)
    got = []
    done = threading.Event()

    def on(topic, payload):
        got.append((topic, payload))
        if len(got) >= len(expected):
            done.set()

    try:
        with ZenohBus("pytest-sub", "client", port, creds) as bus:  # an observer of the replay router
            bus.subscribe("epg/**", on)
            bus.announce()
            assert done.wait(60), f"received {len(got)} of {len(expected)}"
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert len(got) == len(expected)
    assert got == expected


def test_a_live_flight_process_follows_a_replayed_run_to_its_end(log, tmp_path):
    """README: ``epg flight`` on the replay's port re-flies the recorded run (the replay publishes
    on the topics' own keys; a run's processes listen there too, besides their bundles)."""
    from tools.runtime import credentials

    port = free_port()
    creds = credentials.create(tmp_path / "credentials")
    common = ["--port", str(port), "--credentials", str(creds.directory)]
    flight = subprocess.Popen([sys.executable, "-m", "tools.cli", "flight", "--days", "1", *common],
                              stderr=subprocess.PIPE, text=True)
    try:
        rep = subprocess.run([sys.executable, "-m", "tools.cli", "replay", log, "--fast", "--wait-for", "flight",
                              "--quiet", *common], capture_output=True, text=True, timeout=180)
        _, err = flight.communicate(timeout=60)
    finally:
        if flight.poll() is None:
            flight.kill()
    assert rep.returncode == 0, rep.stderr
    assert flight.returncode == 0, err  # it answered every grant and saw the completed run end


def test_a_log_of_other_message_versions_is_refused_in_one_line_naming_them(log, tmp_path, monkeypatch, capsys):
    from interfaces.messages import ClockGrantMsg

    with monkeypatch.context() as mp:   # a log from before the grants named their participants
        mp.setattr(ClockGrantMsg, "SCHEMA_VERSION", 1)
        old = _altered_copy(log, tmp_path / "old.mcap", "none", 0)
    with pytest.raises(replay.LogError, match=r"epg/sim/clock: v1 in the log, v2 here"):
        replay.verify(old, "flight")
    for args in (["replay", "--verify", old], ["replay", old, "--fast", "--port", "1"]):
        assert main(args) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "recorded with other message versions (epg/sim/clock: v1 in the log, v2 here)" in err[0]
    assert replay.check_schemas(log, None) is None   # this checkout's own log
