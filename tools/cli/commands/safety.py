"""`epg safety LOG.mcap [--horizon-days 7] [--out DIR]`: passive safety under a permanent thrust loss."""
from __future__ import annotations

import json
import pathlib
import sys
import time

from tools.errors import InputError


def register(sub) -> None:
    p = sub.add_parser("safety", help="thrust-loss analysis of a run: coast both spacecraft from the logged truth "
                                      "(every orbit through the ellipse setup, every 6 h after) and report the "
                                      "minimum range and radial-cross-track separation")
    p.add_argument("log", help="MCAP file of a run")
    p.add_argument("--horizon-days", type=float, default=7.0, help="coasting horizon after each start (default 7)")
    p.add_argument("--out", default=None, help="output directory (default: the log's directory)")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from tools.cli.runargs import checked_log

    path = checked_log(args.log)
    if not (args.horizon_days > 0 and args.horizon_days <= 60):
        raise InputError(f"--horizon-days: must be in (0, 60], got {args.horizon_days}")
    out = pathlib.Path(args.out) if args.out else path.parent
    out.mkdir(parents=True, exist_ok=True)
    result, data, elapsed = run_analysis(str(path), args.horizon_days)
    if not result["starts"]:
        print("epg safety: the run has no end of the approach: nothing to analyse", file=sys.stderr)
        return 1
    write_outputs(data, result, out, path)
    print_table(data, result, elapsed)
    return 0


def run_analysis(log: str, horizon_days: float, data=None, logged=None):
    """(result, data, timings) for a log (the one-pass log data and dense trajectory reused when given)."""
    from tools.analysis import logdata, thrust_loss

    t0 = time.perf_counter()
    data = data if data is not None else logdata.load(log)
    t1 = time.perf_counter()
    try:
        result = thrust_loss.analyse(data, horizon_days, logged=logged)
    except ValueError as exc:
        raise InputError(f"{log}: {exc}") from None
    t2 = time.perf_counter()
    return result, data, {"read_s": t1 - t0, "analysis_s": t2 - t1}


def write_outputs(data, result: dict, out: pathlib.Path, log: pathlib.Path) -> None:
    """thrust_loss.csv, thrust_loss.png (with matplotlib) and the worst case in summary.json beside the log."""
    from tools.analysis import thrust_loss

    lines = ["start_day,phase,min_range_km,min_range_day,min_rw_km,min_rw_day,branch_day"]
    lines += [",".join(f"{x:.6f}" if isinstance(x, float) else str(x) for x in r) for r in thrust_loss.rows(data, result)]
    (out / "thrust_loss.csv").write_text("\n".join(lines) + "\n")
    try:
        thrust_loss.plot(data, result, out / "thrust_loss.png")
    except Exception as exc:  # noqa: BLE001 - ReportUnavailable (no matplotlib): the table still stands
        print(f"epg safety: no plot: {exc}", file=sys.stderr)
    summary = log.with_name("summary.json")
    if summary.is_file():
        try:
            s = json.loads(summary.read_text())
            s["thrust_loss"] = thrust_loss.summary_entry(result)
            summary.write_text(json.dumps(s, indent=2) + "\n")
        except (OSError, ValueError) as exc:
            print(f"epg safety: {summary} not updated: {exc}", file=sys.stderr)


def print_table(data, result: dict, elapsed: dict) -> None:
    from tools.analysis import thrust_loss

    print(f"thrust loss, {result['horizon_days']:g}-day coast from the logged truth (truth model of the run); "
          f"{result['n_starts']} starts, {result['branches']} propagated branches "
          f"({result['propagated_days']:.1f} spacecraft-days), {elapsed['analysis_s']:.1f} s")
    print(f"{'start day':>9}  {'phase':<17} {'min range km':>12} {'at day':>7}  {'min √(R²+W²) km':>15} {'at day':>7}")
    rows = thrust_loss.rows(data, result)
    last_day = None
    for r in rows:  # every start of the setup, then one a day (the CSV has them all)
        day = int(r[0])
        if r[1] in thrust_loss.SETUP_PHASES or day != last_day or r is rows[-1]:
            print(f"{r[0]:9.2f}  {r[1]:<17} {r[2]:12.3f} {r[3]:7.2f}  {r[4]:15.3f} {r[5]:7.2f}")
        last_day = day
    print(f"worst min range {result['worst_min_range_km']:.3f} km (loss at day {result['worst_min_range_start_t_days']:.2f}, "
          f"closest at day {result['worst_min_range_t_days']:.2f}); worst min √(R²+W²) {result['worst_min_rw_km']:.3f} km "
          f"(loss at day {result['worst_min_rw_start_t_days']:.2f}, at day {result['worst_min_rw_t_days']:.2f})")
