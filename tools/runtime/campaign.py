"""Monte Carlo campaigns on Dask: one whole mission per task, in one process (issue 11).

Each run is :func:`fly_one` on a Dask worker: the campaign's scenario text (fault profile
merged) with the run's seed (campaign seed + index), flown by the in-process runner (the
same components and truth as every other run mode), summarised by
``tools.analysis.summary.compute_summary``. A run whose log is not kept writes no file: its
recorder (the same count check) keeps the few topics the summary reads in memory
(``tools.runtime.mcap_io.MemoryLogWriter``), so the summary is that of the log it would have
written, without the MCAP write and the read back. The dispersions are drawn inside the run from
its seed (``interfaces.faults``), so run K of a campaign is re-flown exactly by
``epg run SCENARIO --seed S --campaign-index K`` (same profile, same days).

Layout of a campaign folder::

    DIR/campaign.json        what the campaign is (scenario text hash, seed, days, profile)
    DIR/runs/<k>/row.json    the run's result row (written last: a finished run)
    DIR/runs/<k>/summary.json, DIR/runs/<k>/error.txt (a failed run), log.mcap (kept runs)
    DIR/results.csv (+ results.parquet when pyarrow is installed), campaign.html, *.png

Resumable: a run with a ``row.json`` is finished and skipped when the same command runs
again. A failed run (exception) is a row with its error; a crashed worker (the process
died) is a row with status ``crashed``; both are retried only with ``retry_failed``.

Dask (``pip install -e '.[campaign]'``) is imported only here: an embedded
``LocalCluster`` (one single-threaded worker process per core asked for) by default, or an
existing scheduler's address, to which the same tasks go unchanged.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import pathlib
import time
import traceback
from typing import Callable, Iterable

#: Summary figures a result row carries (flattened with dots), besides the drawn values.
SUMMARY_KEYS = ("ellipse_established", "rpo_days", "rpo_dv_mps", "keeping_dv_mps", "total_dv_mps", "n_burns",
                "max_burn_s",
                "min_gap_between_burns_s", "min_soc", "min_rw_separation_km", "min_rw_separation_first3d_km",
                "burns_refused", "tc_rejected", "ellipse_km", "ellipse_centre_km", "dv_by_phase_mps",
                "phase_end_days")
WORST_KEPT = 3


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        elif v is None or isinstance(v, (bool, int, float, str)):
            out[key] = v
    return out


def rules_kept(summary: dict, data) -> tuple[bool, str]:
    """The paper's firing rules checked on the truth's thruster events (summary figures):
    firings <= max_firing_s, >= charging_orbits Keplerian periods of the target between
    firings (the scheduler's own period is longer by its 60 s margin), SoC >= min_soc."""
    mu = 3.986004418e14
    a_m = data["target"]["initial_elements"]["a_km"] * 1e3
    gap_s = data["flight"]["charging_orbits"] * 2 * math.pi * math.sqrt(a_m ** 3 / mu)
    bad = []
    if summary.get("max_burn_s", 0.0) > data["chaser"]["thruster"]["max_firing_s"] + 1e-6:
        bad.append(f"firing of {summary['max_burn_s']:.0f} s")
    gap = summary.get("min_gap_between_burns_s")
    if gap is not None and gap < gap_s - 1.0:
        bad.append(f"charging gap {gap:.0f} s < {gap_s:.0f} s")
    soc = summary.get("min_soc")
    if soc is not None and soc < data["chaser"]["battery"]["min_soc"]:
        bad.append(f"SoC {soc:.3f}")
    return not bad, "; ".join(bad)


def reproduce_command(spec: dict, index: int) -> str:
    """The command that re-flies run ``index`` of a campaign (in one process, with its log)."""
    cmd = f"epg run {spec['scenario_arg']} --seed {spec['seed']} --campaign-index {index}"
    if spec.get("faults"):
        cmd += f" --faults {spec['faults']}"
    if spec.get("days") is not None:
        cmd += f" --days {spec['days']:g}"
    return cmd + " --in-process"


def fly_one(job: dict) -> dict:
    """One run (a Dask task): fly, summarise, write ``runs/<k>/``; never raises (a failure is a row)."""
    from interfaces.scenario import parse

    k, seed = job["index"], job["run_seed"]
    run_dir = pathlib.Path(job["out"]) / "runs" / str(k)
    run_dir.mkdir(parents=True, exist_ok=True)
    row = {"index": k, "seed": seed, "status": "ok", "error": "", "wall_s": None,
           "reproduce": job["reproduce"]}
    wall0 = time.perf_counter()  # a benchmark figure, never simulation logic
    try:
        from tools.analysis import logdata
        from tools.analysis.summary import compute_summary
        from tools.runtime import composition
        from tools.runtime.inprocess import run_in_process

        sc = parse(job["text"], job["path"], kind="mission").with_overrides(seed=seed)
        plan = composition.run_plan(sc)
        row.update({f"drawn.{key}": v for key, v in (plan.drawn if plan else {}).items()})
        if plan is not None:   # differential drag: the chaser's ballistic coefficient over the target's, - 1
            t = plan.truth_config
            b = {n: t[n].cd * t[n].drag_area_m2 / t[n].mass_kg
                 for n in ("target", "chaser")}
            row["derived.differential_ballistic_fraction"] = b["chaser"] / b["target"] - 1.0
        # A log that would be deleted is not written: the recorder keeps the summary's topics in
        # memory (same count check; the summary of what the file would hold, see MemoryLogWriter).
        # No work-ahead thread (same messages): the campaign already runs one mission per core,
        # a second thread per run would only add GIL hand-offs (~4 % more CPU, stalls when the
        # thread holding the GIL waits for a core). Nor a child compiling the ground's kernels
        # on a cold numba cache, for the same reason.
        facts = run_in_process(sc, run_dir, command_line=job["reproduce"].split(),
                               memory_topics=None if job["keep_log"] else logdata.TOPICS, overlap=False,
                               warm_kernels=False)
        if not facts["count_check"]["ok"]:
            raise RuntimeError("messages lost between the bus and the recorder")
        if job["keep_log"]:
            summary = compute_summary(str(run_dir / "log.mcap"))
        else:
            summary = compute_summary(None, data=logdata.from_parts(*facts.pop("log_parts")))
        summary["wall_s"] = round(facts["wall_s"], 3)
        (run_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        row.update(_flatten({key: summary.get(key) for key in SUMMARY_KEYS}))
        ok, why = rules_kept(summary, sc.config)
        row["rules_kept"], row["rules_broken"] = ok, why
        row["log"] = str(run_dir / "log.mcap") if job["keep_log"] else ""
        if not job["keep_log"]:   # one an earlier, interrupted --keep-logs attempt left
            (run_dir / "log.mcap").unlink(missing_ok=True)
    except Exception as exc:  # noqa: BLE001 - a failed run is a row, never a lost campaign
        row["status"] = "failed"
        row["error"] = f"{type(exc).__name__}: {exc}".splitlines()[0][:500]
        (run_dir / "error.txt").write_text(traceback.format_exc())
    row["wall_s"] = round(time.perf_counter() - wall0, 3)
    _write_json(run_dir / "row.json", row)
    return row


def _write_json(path: pathlib.Path, obj) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(obj, indent=1, default=str) + "\n")
    os.replace(tmp, path)


def crashed_row(job: dict, error: str) -> dict:
    row = {"index": job["index"], "seed": job["run_seed"], "status": "crashed", "error": error[:500],
           "wall_s": None, "reproduce": job["reproduce"]}
    run_dir = pathlib.Path(job["out"]) / "runs" / str(job["index"])
    run_dir.mkdir(parents=True, exist_ok=True)
    _write_json(run_dir / "row.json", row)
    return row


class CampaignError(ValueError):
    """Bad campaign input (one line)."""


def prepare(out: pathlib.Path, spec: dict) -> None:
    """Create or check DIR/campaign.json: re-running resumes only the same campaign."""
    out.mkdir(parents=True, exist_ok=True)
    f = out / "campaign.json"
    ident = {k: spec[k] for k in ("seed", "days", "faults", "text_sha256")}
    if f.exists():
        old = json.loads(f.read_text())
        diff = [k for k in ident if old.get(k) != ident[k]]
        if diff:
            raise CampaignError(f"{out}: holds another campaign ({diff[0]}: {old.get(diff[0])!r} there, "
                                f"{ident[diff[0]]!r} now); use another --out")
    _write_json(f, {**ident, "scenario_arg": spec["scenario_arg"], "scenario_path": spec["path"]})


def load_rows(out: pathlib.Path) -> dict[int, dict]:
    rows = {}
    for f in (out / "runs").glob("*/row.json"):
        try:
            row = json.loads(f.read_text())
            rows[int(row["index"])] = row
        except (ValueError, KeyError, OSError):
            continue  # a torn row: the run is flown again
    return rows


def make_spec(sc, scenario_arg: str, seed: int, days, faults: str | None) -> dict:
    return {"text": sc.text, "path": sc.path, "scenario_arg": scenario_arg, "seed": seed, "days": days,
            "faults": faults, "text_sha256": hashlib.sha256(sc.text.encode()).hexdigest()}


def jobs_for(spec: dict, out: pathlib.Path, indices: Iterable[int], keep_logs: bool) -> list[dict]:
    return [{"index": k, "run_seed": spec["seed"] + k, "text": spec["text"], "path": spec["path"],
             "out": str(out), "keep_log": keep_logs, "reproduce": reproduce_command(spec, k)} for k in indices]


def open_client(workers: int | None, scheduler: str | None):
    """A Dask client: to ``scheduler`` (tcp://HOST:8786) unchanged, or an embedded LocalCluster."""
    try:
        import dask
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise CampaignError("epg campaign needs Dask: pip install -e '.[campaign]'") from None
    if scheduler:
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, TimeoutError) as exc:
            raise CampaignError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    # one run per worker process (numba kernels are not shared between threads of one run anyway)
    dask.config.set({"distributed.scheduler.allowed-failures": 1, "distributed.worker.daemon": False,
                     "logging.distributed": "error"})
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=40)
    return Client(cluster), cluster


def run_campaign(spec: dict, out: pathlib.Path, runs: int, workers: int | None = None, scheduler: str | None = None,
                 keep_logs: bool = False, retry_failed: bool = False,
                 progress: Callable[[int, int, int], None] | None = None, keep_worst: int = WORST_KEPT,
                 announce: Callable[[str], None] | None = None) -> list[dict]:
    """Fly runs 0..runs-1 (skipping finished ones), keep the worst runs' logs; return all rows by index.

    ``announce``: told (one line) before the worst runs are flown again with their logs."""
    prepare(out, spec)
    rows = load_rows(out)
    todo = [k for k in range(runs) if k not in rows
            or (retry_failed and rows[k].get("status") != "ok")]
    done = sum(1 for k in range(runs) if k in rows and k not in todo)
    failed = sum(1 for k in range(runs) if k in rows and k not in todo and rows[k].get("status") != "ok")
    if progress:
        progress(done, failed, runs)
    held: list = []

    def client():
        if not held:
            held.extend(open_client(workers, scheduler))
        return held[0]

    def each(d: int, f: int, total: int) -> None:   # results.csv is current after every run
        write_results(out, [rows[k] for k in range(runs) if k in rows])
        if progress:
            progress(d, f, total)

    try:
        if todo:
            _fly(client(), jobs_for(spec, out, todo, keep_logs), rows, runs, done, failed, each)
        worst = [] if keep_logs else [
            r["index"] for r in worst_rows([rows[k] for k in range(runs) if k in rows], keep_worst)
            if r.get("status") == "ok" and not r.get("log")]
        if worst:   # re-fly the worst runs with their logs (deterministic: the same rows)
            if announce:
                announce(f"epg campaign: flying the {len(worst)} worst runs again to keep their logs "
                         f"(runs {', '.join(map(str, worst))})")
            again: dict[int, dict] = {}
            _fly(client(), jobs_for(spec, out, worst, True), again, len(worst), 0, 0, None)
            for k, r in again.items():
                r["refly_identical"] = _same_outcome(rows[k], r)
                rows[k] = r
                _write_json(out / "runs" / str(k) / "row.json", r)
    finally:
        if held:
            held[0].close()
            if held[1] is not None:
                held[1].close()
    return [rows[k] for k in range(runs) if k in rows]


def _same_outcome(a: dict, b: dict) -> bool:
    keys = {k for k in a if k not in ("wall_s", "log", "refly_identical")} | {k for k in b if k not in ("wall_s", "log", "refly_identical")}
    return all(a.get(k) == b.get(k) for k in keys)


def _fly(client, jobs: list[dict], rows: dict, total: int, done: int, failed: int, progress) -> None:
    from dask.distributed import as_completed

    futures = {client.submit(fly_one, job, key=f"epg-run-{job['index']}-{job['run_seed']}-{job['keep_log']}",
                             pure=False): job for job in jobs}
    for fut in as_completed(futures):
        job = futures[fut]
        try:
            row = fut.result()
        except Exception as exc:  # noqa: BLE001 - KilledWorker & co: the process died under the run
            row = crashed_row(job, f"{type(exc).__name__}: {exc}".splitlines()[0])
        rows[job["index"]] = row
        done += 1
        failed += row.get("status") != "ok"
        if progress:
            progress(done, failed, total)


def badness(row: dict) -> tuple:
    """Sort key, worst first: crashed/failed, rules broken, no ellipse, then ΔV and RPO."""
    return (row.get("status") != "ok", not row.get("rules_kept", False), not row.get("ellipse_established", False),
            row.get("rpo_dv_mps") or 0.0, row.get("rpo_days") or 0.0)


def worst_rows(rows: list[dict], n: int) -> list[dict]:
    return sorted(rows, key=badness, reverse=True)[:n]


def write_results(out: pathlib.Path, rows: list[dict]) -> list[pathlib.Path]:
    """DIR/results.csv (always) and DIR/results.parquet (when pyarrow is installed), one row per run."""
    import csv

    first = ["index", "seed", "status", "error", "wall_s", "ellipse_established", "rules_kept", "rpo_days",
             "rpo_dv_mps", "keeping_dv_mps", "total_dv_mps", "n_burns"]
    cols = first + sorted({k for r in rows for k in r} - set(first))
    paths = [out / "results.csv"]
    with open(paths[0], "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in cols})
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return paths
    table = pa.Table.from_pylist([{k: r.get(k) for k in cols} for r in rows])
    pq.write_table(table, out / "results.parquet")
    return paths + [out / "results.parquet"]

