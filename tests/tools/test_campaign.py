"""epg campaign (issue 11): 4 short runs on the embedded Dask cluster, resume, re-fly; one run through a
separately started `dask scheduler` + `dask worker`; a failed run is a row."""
import csv
import json
import os
import pathlib
import subprocess
import sys
import time

import pytest

pytest.importorskip("distributed")

from tools.cli.runargs import free_port  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]
PROFILE = """dispersions:
  per_run:
    chaser.drag_area_m2: {sigma_fraction: 0.1}
    force_model.drag.f107_f107a_sfu: {uniform: [70.0, 250.0]}
    thruster.level_bias_fraction: {sigma: 0.03}
  per_firing:
    thruster.level_sigma_fraction: 0.03
"""
DAYS = "0.6"   # commissioning (0.3 d) and the first ellipse-setup firings


def _epg(*args, cwd, timeout=900):
    return subprocess.run([sys.executable, "-m", "tools.cli", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=timeout, env={**os.environ, "PYTHONPATH": str(ROOT)})


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    d = tmp_path_factory.mktemp("campaign")
    (d / "disp.yaml").write_text(PROFILE)
    args = ("campaign", "short_setup", "--runs", "4", "--days", DAYS, "--faults", str(d / "disp.yaml"),
            "--workers", "2", "--out", str(d / "out"), "--seed", "10")
    p = _epg(*args, cwd=d)
    assert p.returncode == 0, p.stderr
    return d, args, p


def _rows(out):
    with open(out / "results.csv") as f:
        return list(csv.DictReader(f))


def test_four_runs_one_row_each_with_their_seed_draws_and_figures(campaign):
    d, _, p = campaign
    rows = _rows(d / "out")
    assert [int(r["index"]) for r in rows] == [0, 1, 2, 3]
    assert [int(r["seed"]) for r in rows] == [10, 11, 12, 13]
    assert all(r["status"] == "ok" and r["rules_kept"] == "True" for r in rows)
    areas = {r["drawn.chaser.drag_area_m2"] for r in rows}
    assert len(areas) == 4                                     # drawn per run
    for r in rows:
        s = json.loads((d / "out" / "runs" / r["index"] / "summary.json").read_text())
        assert float(r["total_dv_mps"]) == s["total_dv_mps"]
    kept = sorted((d / "out" / "runs").glob("*/log.mcap"))
    assert len(kept) == 3                                      # no per-run log but the 3 worst runs'
    # the worst runs, flown first without a log file (recorded in memory), then again with it: same rows
    assert sorted(r["index"] for r in rows if r["refly_identical"] == "True") == sorted(k.parent.name for k in kept)
    assert (d / "out" / "campaign.html").exists() and (d / "out" / "distributions.png").exists()
    assert "4/4 runs" in p.stderr and "0 failed" in p.stderr and "ETA" in p.stderr


def test_a_run_is_re_flown_exactly_by_its_reproduce_command(campaign):
    d, _, _ = campaign
    row = next(r for r in _rows(d / "out") if r["index"] == "2")
    cmd = row["reproduce"].split()
    assert cmd[:2] == ["epg", "run"] and "--campaign-index" in cmd
    p = _epg(*cmd[1:], "--out", str(d / "again"), "--no-report", "--quiet", cwd=d)
    assert p.returncode == 0, p.stderr
    from tools.analysis.summary import compute_summary

    s = compute_summary(str(d / "again" / "log.mcap"))
    ref = json.loads((d / "out" / "runs" / "2" / "summary.json").read_text())
    for k in ("total_dv_mps", "n_burns", "min_soc", "messages", "phase_end_days"):
        assert s[k] == ref[k], k


def test_rerunning_the_same_command_skips_finished_runs(campaign):
    d, args, _ = campaign
    before = {r["index"]: r["wall_s"] for r in _rows(d / "out")}
    p = _epg(*args, "--no-report", cwd=d)
    assert p.returncode == 0, p.stderr
    assert {r["index"]: r["wall_s"] for r in _rows(d / "out")} == before     # nothing flown again
    other = _epg(*[a if a != "10" else "11" for a in args], cwd=d)
    assert other.returncode == 2 and "holds another campaign (seed" in other.stderr


def test_a_failed_run_is_a_row_with_its_error(tmp_path):
    from tools.runtime.campaign import fly_one

    row = fly_one({"index": 0, "run_seed": 1, "text": "scenario: {name: x}\n", "path": "bad.yaml",
                   "out": str(tmp_path), "keep_log": False, "reproduce": "epg run bad.yaml"})
    assert row["status"] == "failed" and row["error"].startswith("ScenarioError: bad.yaml:")
    assert json.loads((tmp_path / "runs" / "0" / "row.json").read_text())["status"] == "failed"
    assert "Traceback" in (tmp_path / "runs" / "0" / "error.txt").read_text()


def _wait_port(port, timeout_s=60.0):
    import socket

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return True
        time.sleep(0.2)
    return False


def test_one_run_through_a_separate_dask_scheduler_and_worker(tmp_path):
    port = free_port()
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    sched = subprocess.Popen([*dask, "--host", "127.0.0.1", "--port", str(port), "--dashboard-address", ":0",
                              "--no-dashboard"], env=env, cwd=tmp_path, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    worker = None
    try:
        assert _wait_port(port), "the dask scheduler did not start"
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", f"tcp://127.0.0.1:{port}",
                                   "--nthreads", "1", "--nworkers", "1", "--no-dashboard", "--host", "127.0.0.1"],
                                  env=env, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        p = _epg("campaign", "short_setup", "--runs", "1", "--days", "0.4", "--scheduler", f"tcp://127.0.0.1:{port}",
                 "--out", str(tmp_path / "out"), "--no-report", cwd=tmp_path)
        assert p.returncode == 0, p.stderr
        rows = _rows(tmp_path / "out")
        assert len(rows) == 1 and rows[0]["status"] == "ok" and rows[0]["seed"] == "1"
        assert (tmp_path / "out" / "runs" / "0" / "summary.json").exists()
    finally:
        for proc in (worker, sched):
            if proc is not None and proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(20)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
