"""Stress benchmark: the short scenario over zenoh (four real processes), repeated, under CPU load.

Each run is ``epg run short_setup --days D`` through the orchestrator (sim router, flight,
ground, recorder), while ``hogs`` busy-loop processes (one per core by default) compete for
the CPU. Load widens every race between zenoh declarations and the first messages, so this
is where a lost message shows. A run fails if any process fails; messages lost are the
recorder's count check (published totals carried by RunEnd minus messages recorded, per
topic), read from the run's log.

The hogs are bounded twice: each exits by itself after ``HOG_LIMIT_S`` of wall time, and
all are killed (by their pid) when the benchmark ends, however it ends.
"""
from __future__ import annotations

import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

NAME = "stress"
HELP = ("short scenario over zenoh, N runs with a CPU hog per core: runs, failures, messages lost "
        "(--runs, --hogs, --days)")
RUNS = 5
DAYS = 2.0
RUN_TIMEOUT_S = 600.0
HOG_LIMIT_S = 3600.0

#: A busy loop that ends by itself after argv[1] seconds (so a killed benchmark leaves no hog).
_HOG = "import sys, time\nend = time.monotonic() + float(sys.argv[1])\nwhile time.monotonic() < end:\n    pass\n"


def start_hogs(n: int, limit_s: float = HOG_LIMIT_S) -> list[subprocess.Popen]:
    return [subprocess.Popen([sys.executable, "-c", _HOG, repr(float(limit_s))],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(max(0, n))]


def stop_hogs(hogs: list[subprocess.Popen]) -> None:
    for p in hogs:
        if p.poll() is None:
            p.kill()
    for p in hogs:
        p.wait()


def lost_in_log(log: pathlib.Path) -> tuple[int | None, str]:
    """(messages lost, detail) from the recorder's count check; None if the log has no check."""
    from tools.runtime.mcap_io import read_metadata

    try:
        cc = read_metadata(str(log)).get("count_check")
    except Exception as exc:  # noqa: BLE001 - a log the failure left unreadable
        return None, f"log unreadable ({type(exc).__name__})"
    if not cc:
        return None, "no count check in the log"
    diff = json.loads(cc["differences"])
    lost = sum(max(0, d["published"] - d["recorded"]) for d in diff.values())
    extra = sum(max(0, d["recorded"] - d["published"]) for d in diff.values())
    gaps = json.loads(cc["sequence_gaps"])
    detail = "; ".join([f"{t}: published {d['published']}, recorded {d['recorded']}" for t, d in diff.items()]
                       + list(gaps)[:3])
    if extra:
        detail += f" ({extra} recorded more than published)"
    return lost, detail


def stress(runs: int = RUNS, hogs: int | None = None, days: float = DAYS, out_root: str | None = None,
           timeout_s: float = RUN_TIMEOUT_S, scenario_name: str = "short_setup") -> dict:
    """Run the scenario ``runs`` times over zenoh with ``hogs`` CPU hogs; the per-run results."""
    from interfaces import scenario
    from tools.cli.runargs import free_port
    from tools.runtime.orchestrator import run_processes

    n_hogs = (os.cpu_count() or 1) if hogs is None else hogs
    sc = scenario.load(scenario.resolve(scenario_name)).with_overrides(days=days)
    results = []
    root = pathlib.Path(out_root) if out_root else pathlib.Path(tempfile.mkdtemp(prefix="epg-stress-"))
    hog_procs = start_hogs(n_hogs)
    try:
        for i in range(runs):
            out = root / f"run{i:03d}"
            t0 = time.monotonic()
            error = None
            try:
                run_processes(scenario_name, sc, out, free_port(), days, None,
                              ["epg", "bench", "stress"], show_progress=False, timeout_s=timeout_s)
            except RuntimeError as exc:
                error = str(exc)
            wall = time.monotonic() - t0
            lost, detail = lost_in_log(out / "log.mcap")
            if error is None and lost == 0 and not out_root:
                shutil.rmtree(out, ignore_errors=True)  # keep only the failed runs' folders
            results.append({"run": i, "ok": error is None, "wall_s": round(wall, 1), "lost": lost,
                            "error": error, "count_detail": detail})
            print(f"  stress run {i + 1}/{runs}: {'ok' if error is None else 'FAILED'} in {wall:.1f} s, "
                  f"lost {'?' if lost is None else lost}"
                  + (f": {error[:300]}" if error else "") + (f" [{detail}]" if detail else ""),
                  file=sys.stderr, flush=True)
    finally:
        stop_hogs(hog_procs)
    if not out_root and not any(root.iterdir()):
        root.rmdir()
    return {"scenario": f"{scenario_name}, {days:g} days", "hogs": n_hogs, "results": results, "folder": str(root)}


def run(args) -> dict:
    runs = getattr(args, "runs", None) or RUNS
    hogs = getattr(args, "hogs", None)
    days = getattr(args, "days", None) or DAYS
    r = stress(runs, hogs, days)
    res = r["results"]
    walls = sorted(x["wall_s"] for x in res)
    return {
        "scenario": r["scenario"],
        "cpu hogs": r["hogs"],
        "runs": len(res),
        "failed runs": sum(not x["ok"] for x in res),
        "messages lost (count check)": sum(x["lost"] or 0 for x in res),
        "runs without a count check": sum(x["lost"] is None for x in res),
        "wall per run, median (s)": walls[len(walls) // 2] if walls else None,
        "failed runs' folders": r["folder"] if any(not x["ok"] for x in res) else "-",
        "failures": [f"run {x['run']}: {(x['error'] or '')[:200]}" for x in res if not x["ok"]],
    }
