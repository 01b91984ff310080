"""The first run of a checkout: the ground's kernels compile beside the truth's, and the user
sees why the run waits.

Properties: on a cold cache the in-process run starts one ``python -m ground.warm`` child and
no child outlives the run (a short run kills it); on a warm cache, or in a campaign run, none is
started; the same messages either way (compiling changes no result). The simulator's stall
reports reach the user while the run waits, once each, whole lines only.
"""
from __future__ import annotations

import io
import subprocess

from interfaces.scenario import default_path, load
from tools.cli.progress import ProgressBar
from tools.runtime import composition, inprocess, mcap_io
from tools.runtime.orchestrator import _StallNotes


def _records(path):
    return [(t, bytes(d), n) for t, d, n, _ in mcap_io.iter_raw(str(path))]


def test_cold_cache_starts_one_child_and_none_outlives_the_run(tmp_path, monkeypatch):
    monkeypatch.setenv("EPG_UPLINK_KEY", "7c" * 32)
    sc = load(default_path()).with_overrides(days=0.2)
    inprocess.run_in_process(sc, tmp_path / "plain", ["pytest"])     # (the checkout's cache: warm)
    started = []

    class Recorded(subprocess.Popen):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            if "ground.warm" in a[0]:    # (the manifest asks git for the revision too)
                started.append(self)

    monkeypatch.setattr(inprocess.subprocess, "Popen", Recorded)
    inprocess.run_in_process(sc, tmp_path / "warm", ["pytest"])
    assert started == []                                            # nothing to compile: no child
    monkeypatch.setattr(composition, "cold_kernels", lambda name: name == "ground")
    inprocess.run_in_process(sc, tmp_path / "campaign", ["pytest"], warm_kernels=False)
    assert started == []
    inprocess.run_in_process(sc, tmp_path / "cold", ["pytest"])
    assert len(started) == 1 and started[0].args[1:] == ["-m", "ground.warm"]
    assert started[0].poll() is not None                            # finished or killed: not left behind
    assert _records(tmp_path / "cold" / "log.mcap") == _records(tmp_path / "plain" / "log.mcap")


def test_stall_notes_are_shown_as_they_come_once_each(tmp_path, capsys):
    log = tmp_path / "sim.stderr.log"
    log.write_text("epg sim: something else\nepg sim: stalled: no grant for 5.0 s after grant 1 (x)\nepg sim: stal")
    notes = _StallNotes(log, None)
    notes.poll()
    assert capsys.readouterr().err == "epg run: note: epg sim: stalled: no grant for 5.0 s after grant 1 (x)\n"
    notes.poll()
    assert capsys.readouterr().err == ""                             # once each; half a line waits
    with open(log, "a") as f:
        f.write("led: grant 1 resumed after 12.9 s of wall time\n")
    notes.poll()
    assert capsys.readouterr().err == "epg run: note: epg sim: stalled: grant 1 resumed after 12.9 s of wall time\n"
    _StallNotes(tmp_path / "missing.log", None).poll()               # no log yet: nothing, no error


def test_a_note_goes_above_the_bar():
    out = io.StringIO()
    bar = ProgressBar(2.0, "epg run", stream=out)
    bar.note("epg run: note: hello")
    assert out.getvalue() == "epg run: note: hello\n"                # not a terminal: a plain line


def test_the_zenoh_participant_warms_on_a_daemon_thread_and_a_failure_is_one_note(monkeypatch, capsys):
    import threading

    from tools.runtime import processes

    ran = []
    monkeypatch.setattr(composition, "cold_kernels", lambda name: True)
    monkeypatch.setattr(composition, "warm_kernels",
                        lambda name: ran.append((name, threading.current_thread().daemon)))
    processes._warm_kernels_beside("ground")
    for t in [t for t in threading.enumerate() if t.name == "ground-warm-kernels"]:
        t.join(5)
    assert ran == [("ground", True)]                    # off the receiving and main threads

    def broken(name):
        raise RuntimeError("no compiler")
    monkeypatch.setattr(composition, "warm_kernels", broken)
    processes._warm_kernels_beside("ground")
    for t in [t for t in threading.enumerate() if t.name == "ground-warm-kernels"]:
        t.join(5)
    assert capsys.readouterr().err.strip() == ("epg ground: note: compiling the numba kernels ahead failed "
                                               "(RuntimeError: no compiler)")
    monkeypatch.setattr(composition, "cold_kernels", lambda name: False)
    processes._warm_kernels_beside("ground")
    assert not [t for t in threading.enumerate() if t.name == "ground-warm-kernels"]
