"""The SIL backbone end to end: real processes over zenoh, faked (simulated) time, MCAP.

`epg run` on a short scenario over zenoh and `epg run --in-process` must give identical
payloads in the same order; the MCAP must hold a channel for every topic, the counts the
publishers reported, the manifest, and start at the scenario epoch.
"""
import json
import os
import signal
import subprocess
import sys
import time

import pytest
from mcap.reader import make_reader

from interfaces import registry, scenario
from tools.runtime.mcap_io import iter_raw, read_metadata

DAYS = "1.5"
EPOCH_NS = scenario.load(scenario.default_path()).epoch_ns


def _epg(*args, cwd, timeout=600, env=None):
    return subprocess.run([sys.executable, "-m", "tools.cli", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=timeout, env=env)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("sil")
    # (the processes' facts, no timers: tools/runtime/timing.py; they change no message)
    facts = {**os.environ, "EPG_TIMING_DIR": str(base / "timing"), "EPG_TIMING_SPLIT": "0",
             "EPG_PROVISIONAL_GRANTS": "1"}   # (the default: tools/runtime/zenoh_bus.py)
    z = _epg("run", "--days", DAYS, "--seed", "7", "--out", str(base / "zenoh"), "--no-report", "--quiet", cwd=base,
             env=facts)
    assert z.returncode == 0, z.stderr
    i = _epg("run", "--days", DAYS, "--seed", "7", "--out", str(base / "inproc"), "--in-process", "--no-report",
             "--quiet", cwd=base)
    assert i.returncode == 0, i.stderr
    return base / "zenoh" / "log.mcap", base / "inproc" / "log.mcap"


def _ordered(path):
    msgs = [(log, topic, json.loads(data)["seq"], data) for topic, data, log, _ in iter_raw(str(path))]
    msgs.sort(key=lambda m: (m[0], m[1], m[2]))
    return msgs


def test_zenoh_and_in_process_runs_give_identical_payloads_in_the_same_order(runs):
    z, i = (_ordered(p) for p in runs)
    assert len(z) == len(i) > 1000
    for a, b in zip(z, i):
        assert a == b


def test_the_zenoh_run_took_most_poll_grants_provisionally(runs):
    """The identical logs above were made with provisional grants (tools.runtime.node.SimNode):
    in commissioning nearly every grant is a flight poll, so most go out provisionally."""
    sim = json.loads((runs[0].parent.parent / "timing" / "sim.json").read_text())["facts"]
    grants = sum(1 for topic, _, _, _ in iter_raw(str(runs[0])) if topic == "epg/sim/clock")
    assert sim["provisional_sent"] >= sim["provisional_taken"] > grants // 3


def _file_order(path):
    from mcap.reader import NonSeekingReader

    with open(path, "rb") as fh:
        return [(c.topic, m.log_time, m.publish_time, m.sequence, m.data)
                for _, c, m in NonSeekingReader(fh).iter_messages()]


def test_zenoh_and_in_process_logs_hold_the_same_messages_times_and_chunks(runs):
    """Log and publish times come from the protocol, not the transport: same file order, same chunks."""
    z, i = (_file_order(p) for p in runs)
    assert z == i
    assert all(pub <= log for _, log, pub, _, _ in z)
    chunks = []
    for p in runs:
        with open(p, "rb") as fh:
            chunks.append([(c.message_start_time, c.message_end_time, c.uncompressed_size)
                           for c in make_reader(fh).get_summary().chunk_indexes])
    # a chunk ends with the first grant CHUNK_SPAN_NS (1 h) after it began: more than one per 2 simulated hours
    assert chunks[0] == chunks[1] and len(chunks[0]) > float(DAYS) * 24 / 2


def test_log_has_a_schema_channel_per_topic_and_matching_counts(runs):
    zpath, _ = runs
    with open(zpath, "rb") as fh:
        summary = make_reader(fh).get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    for topic, ch in channels.items():
        schema = summary.schemas[ch.schema_id]
        assert ch.message_encoding == "json" and schema.encoding == "jsonschema"
        assert json.loads(schema.data)["title"] == registry.schema_name(registry.type_for_topic(topic))
    for must in ("epg/sim/clock", "epg/sim/gnss/target", "epg/sim/gnss/chaser", "epg/time/request/flight",
                 "epg/time/request/ground", "epg/sim/run_end", "epg/sim/truth/chaser"):
        assert must in channels
    meta = read_metadata(str(zpath))
    check = {k: json.loads(v) for k, v in meta["count_check"].items()}
    assert check["ok"] is True and check["differences"] == {}
    counts = {channels_topic: n for channels_topic, n in
              ((summary.channels[cid].topic, n) for cid, n in summary.statistics.channel_message_counts.items())}
    assert counts == check["published"]
    assert summary.statistics.message_start_time == EPOCH_NS
    assert summary.statistics.message_end_time == EPOCH_NS + int(float(DAYS) * 86400e9)
    man = meta["manifest"]
    assert "scenario_text" in man and man["seed"] == "7" and "git_revision" in man
    assert "numpy" in json.loads(man["package_versions"]) and "--days" in json.loads(man["command_line"])


@pytest.mark.parametrize("victim", ["recorder", "flight"])
def test_killing_a_process_stops_the_run_naming_it(tmp_path, victim):
    from tools.cli.runargs import free_port

    port = free_port()
    p = subprocess.Popen([sys.executable, "-m", "tools.cli", "run", "--days", "60", "--out", str(tmp_path / "k"),
                          "--no-report", "--quiet", "--port", str(port)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        pid = None
        deadline = time.monotonic() + 120
        while pid is None and time.monotonic() < deadline:
            if p.poll() is not None:
                pytest.fail(f"epg run ended before the {victim} could be killed: {p.communicate()[1]}")
            cmd = "record" if victim == "recorder" else victim
            out = subprocess.run(["pgrep", "-f", f"tools.cli {cmd} .*--port {port}"], capture_output=True, text=True)
            pid = int(out.stdout.split()[0]) if out.stdout.strip() else None
            time.sleep(0.2)
        assert pid, f"{victim} process never started"
        time.sleep(2.0)
        os.kill(pid, signal.SIGKILL)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 1
    assert f"{victim} process failed" in err and "SIGKILL" in err
