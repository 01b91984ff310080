"""`epg bench stress` once in CI: the short scenario over zenoh (four real processes, faked
time) while a CPU hog competes for a core; the run must succeed with nothing lost.

Before the publishers were replaced by session puts and the recorder waited for RunEnd's
totals, 6 runs of 6 failed this way on the 2-core machine (one lost time request, five
"exited before the end of the run"): see tools/bench/stress.py.
"""
from tools.bench.stress import stress


def test_one_stressed_zenoh_run_completes_with_every_message_recorded(tmp_path):
    r = stress(runs=1, hogs=1, days=1.0, out_root=str(tmp_path), timeout_s=240.0)
    (res,) = r["results"]
    assert res["ok"], res["error"]
    assert res["lost"] == 0, res["count_detail"]
    assert r["hogs"] == 1
