"""The opt-in CPU timers of `epg bench mission` (tools/runtime/timing.py)."""
import time

from tools.runtime import timing


def _burn(seconds: float) -> None:
    t0 = time.thread_time()
    while time.thread_time() - t0 < seconds:
        pass


def test_nested_calls_are_charged_to_their_own_category_and_the_split_adds_up():
    inner = timing.timed("t-inner", lambda: _burn(0.05))

    def outer_body():
        _burn(0.05)
        inner()
        inner()

    outer = timing.timed("t-outer", outer_body)
    c0 = time.thread_time()
    outer()
    spent = time.thread_time() - c0
    cats = timing.report()["categories"]
    assert cats["t-inner"]["calls"] == 2 and cats["t-outer"]["calls"] == 1
    # exclusive: the outer category holds only its own 0.05 s, the inner one both calls' 0.1 s
    assert 0.1 <= cats["t-inner"]["cpu_s"] < 0.1 + 0.03
    assert 0.05 <= cats["t-outer"]["cpu_s"] < 0.05 + 0.03
    assert abs(cats["t-inner"]["cpu_s"] + cats["t-outer"]["cpu_s"] - spent) < 0.01


def test_an_exception_still_closes_the_timer():
    def fail():
        _burn(0.01)
        raise ValueError("x")

    f = timing.timed("t-fail", fail)
    try:
        f()
    except ValueError:
        pass
    after = timing.timed("t-after", lambda: _burn(0.02))
    after()
    cats = timing.report()["categories"]
    assert cats["t-fail"]["cpu_s"] >= 0.01 and cats["t-after"]["cpu_s"] >= 0.02
    assert cats["t-fail"]["cpu_s"] < 0.01 + 0.02  # the later call is not charged to the failed one


def test_an_in_process_run_reports_its_cpu_split_and_the_split_fits_in_the_process_cpu(tmp_path):
    import json
    import os
    import subprocess
    import sys

    env = dict(os.environ, EPG_TIMING_DIR=str(tmp_path / "timing"))
    done = subprocess.run([sys.executable, "-m", "tools.cli", "run", "--in-process", "--days", "0.1", "--no-report",
                           "--quiet", "--out", str(tmp_path / "run")], env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    rep = json.loads((tmp_path / "timing" / "in-process.json").read_text())
    cats = rep["categories"]
    for c in ("truth", "flight", "ground", "codec", "transport", "recorder", "node"):
        assert cats[c]["calls"] > 0, c
    assert sum(c["cpu_s"] for c in cats.values()) <= rep["cpu_s"]
    # every message is encoded once and written once: the recorder saw what was published
    assert rep["facts"]["recorded_messages"] == rep["facts"]["messages"]
    assert rep["loop_wall_s"] > 0 and rep["first_grant_s"] > 0


_STAGE_WITH_A_WORKER = """
import json, multiprocessing as mp, time
from tools.runtime import timing

def burn(seconds):
    t0 = time.thread_time()
    while time.thread_time() - t0 < seconds:
        pass

def work():
    burn(0.03)
    with mp.get_context("fork").Pool(1) as pool:
        pool.apply(burn, (0.15,))  # CPU in a worker: invisible to the thread clock and to os.times().user

timing.stage_timed("t-stage", work)()
print(json.dumps(timing.report()["stages"]["t-stage"]))
"""


def test_a_stage_counts_the_cpu_of_its_forked_workers_apart_from_its_own():
    """In a fresh interpreter: a stage counts its process's CPU (``os.times``), so in the test
    process any other thread's work, or a collection of its large heap, would be counted too (seen
    on a fresh clone's CI: 0.32 s for a 0.03 s part)."""
    import json
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", _STAGE_WITH_A_WORKER], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    st = json.loads(done.stdout.strip().splitlines()[-1])
    assert st["calls"] == 1
    assert 0.15 - 0.02 <= st["children_cpu_s"] < 0.15 + 0.15   # os.times() counts in 10 ms clock ticks
    assert 0.03 <= st["cpu_s"] < 0.15   # the parent's own part, without the worker's
    assert st["wall_s"] >= 0.15


def test_without_the_split_a_run_has_its_marks_and_facts_but_no_timer(tmp_path):
    """EPG_TIMING_SPLIT=0 (the plain runs of `epg bench mission`): the loop's wall, the first
    grant and the message count are there; no category and no wall timer wraps a hot path."""
    import json
    import os
    import subprocess
    import sys

    env = dict(os.environ, EPG_TIMING_DIR=str(tmp_path / "timing"), EPG_TIMING_SPLIT="0")
    done = subprocess.run([sys.executable, "-m", "tools.cli", "run", "--in-process", "--days", "0.1", "--no-report",
                           "--quiet", "--out", str(tmp_path / "run")], env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    rep = json.loads((tmp_path / "timing" / "in-process.json").read_text())
    assert rep["categories"] == {} and rep["walls"] == {}
    assert rep["loop_wall_s"] > 0 and rep["first_grant_s"] > 0 and rep["cpu_s"] > 0
    assert rep["facts"]["messages"] > 0
