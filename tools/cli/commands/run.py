"""`epg run [SCENARIO]`: run a whole scenario end to end and write OUT/log.mcap (+ summary, report)."""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import pathlib
import sys

from tools.cli.runargs import add_scenario_args, free_port, load_scenario, port_or_free_arg


def register(sub) -> None:
    p = sub.add_parser("run", help="run a scenario end to end (sim, flight, ground, recorder as processes)")
    add_scenario_args(p, port=False)
    p.add_argument("--out", default=None, help="output directory (default runs/<scenario>-<time>/)")
    p.add_argument("--in-process", action="store_true",
                   help="run the same components in one process over the in-memory bus")
    p.add_argument("--port", type=port_or_free_arg, default=0, help="zenoh router port (default: a free one)")
    p.add_argument("--no-report", action="store_true", help="skip the summary and plots at the end")
    p.add_argument("--safety", action="store_true",
                   help="also run the thrust-loss analysis at the end (epg safety: ~25 s CPU for the default run, "
                        "~340 spacecraft-days of truth propagation; its worst case joins summary.json)")
    p.add_argument("--no-safety", action="store_true", help=argparse.SUPPRESS)  # the default since issue 12
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--campaign-index", type=int, default=None, metavar="K",
                   help="re-fly run K of a campaign: seed = --seed (the campaign seed) + K")
    p.set_defaults(func=_run)


RUNS = pathlib.Path("runs")


def default_out(name: str, root: pathlib.Path = RUNS) -> pathlib.Path:
    """``runs/<name>-<time>/``: always a folder directly under the output root.

    The scenario name is validated as a name (``interfaces.scenario_config.NAME_RE``); this
    check holds even if it were not: a name that would leave the root is refused.
    """
    from tools.errors import InputError

    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")  # a file name, not simulation logic
    out = root / f"{name}-{stamp}"
    if out.parent != root or name in ("", ".", "..") or "/" in name or "\\" in name \
            or out.resolve().parent != root.resolve():
        raise InputError(f"scenario.name: {name!r} would put the run folder outside {root}/")
    return out


def _run(args) -> int:
    sc = load_scenario(args)
    if not args.in_process:   # a bad switch is one line before anything is written
        from tools.runtime.zenoh_bus import check_env

        check_env()
    out = pathlib.Path(args.out) if args.out else default_out(sc.name)
    cmdline = ["epg", *sys.argv[1:]]
    days = (sc.end_ns - sc.epoch_ns) / 86400e9
    print(f"epg run: {sc.name} ({days:.2f} simulated days, seed {sc.seed}, "
          f"{'in-process' if args.in_process else 'zenoh, 4 processes'}) -> {out}/", file=sys.stderr)
    if args.in_process:
        from tools.runtime.inprocess import run_in_process
        from tools.cli.progress import ProgressBar
        from tools.runtime.recorder import describe_mismatch

        bar = None if args.quiet else ProgressBar(days, "epg run")
        cb = None if bar is None else (lambda done, total, steps: bar.update(done / 86400e9, steps + 1))
        facts = run_in_process(sc, out, cmdline, progress=cb)
        if bar:
            bar.close()
        if not facts["count_check"]["ok"]:
            print(f"epg run: MESSAGES LOST: {describe_mismatch(facts['count_check'])}", file=sys.stderr)
            return 1
    else:
        from tools.runtime.orchestrator import run_processes

        port = args.port or free_port()
        scenario_arg, days_arg, seed_arg = args.scenario or "ep_gemini", args.days, args.seed
        if args.faults or args.campaign_index is not None:
            # the processes load the exact text that runs (profile merged, seed and days applied)
            out.mkdir(parents=True, exist_ok=True)
            (out / "scenario.yaml").write_text(sc.text)
            scenario_arg, days_arg, seed_arg = str((out / "scenario.yaml").resolve()), None, None
        try:
            facts = run_processes(scenario_arg, sc, out, port, days_arg, seed_arg, cmdline,
                                  show_progress=not args.quiet)
        except RuntimeError as exc:
            print(f"epg run: {exc}", file=sys.stderr)
            if getattr(exc, "signame", None):
                print(f"epg run: the log is finished: epg info {out / 'log.mcap'}", file=sys.stderr)
                return 130 if exc.signame == "SIGINT" else 143
            return 1
    log = out / "log.mcap"
    loop = f", first to last grant {facts['loop_wall_s']:.1f} s" if facts.get("loop_wall_s") else ""
    print(f"epg run: done in {facts['wall_s']:.1f} s wall ({days * 86400 / max(facts['wall_s'], 1e-9):,.0f}x real "
          f"time, {facts['steps']} grants{loop}); log: {log}", file=sys.stderr)
    if not args.no_report:
        post_run(out, facts, safety=args.safety and not args.no_safety)
    return 0


def headline(summary: dict) -> list[str]:
    """The mission result in a few lines, beside the paper's (AAS 23-296, :mod:`tools.analysis.paper`)."""
    from tools.analysis import paper

    if not summary.get("ellipse_established"):
        phases = ", ".join(f"{p} until day {d:.1f}" for p, d in (summary.get("phase_end_days") or {}).items())
        return [f"safety ellipse not established (yet): {phases or 'no phase change'}; "
                f"dV {summary.get('total_dv_mps', 0.0):.2f} m/s"]
    e = summary.get("ellipse_km") or {}
    keep = (summary.get("dv_by_phase_mps") or {}).get("keeping", 0.0)   # the paper has no keeping
    lines = [
        f"safety ellipse established after a {summary['rpo_days']:.1f}-day RPO (paper: {paper.RPO_DAYS:g} d)",
        f"dV {summary['total_dv_mps'] - keep:.2f} m/s (paper: {paper.DV_M_S:g} m/s of {paper.DV_CAPACITY_M_S:g})"
        + (f" + {keep:.2f} m/s of ellipse keeping" if keep else ""),
        "ellipse R x A x C " + " x ".join(f"{e.get(k, float('nan')):.1f}" for k in ("radial", "along_track", "cross_track"))
        + f" km (paper: {' x '.join(f'{x:g}' for x in paper.ELLIPSE_KM)}; "
        f"ideal {' x '.join(f'{x:g}' for x in paper.IDEAL_ELLIPSE_KM)})",
    ]
    if summary.get("min_rw_separation_km") is not None:
        lines.append(f"passive safety (dense truth after the approach): min sqrt(R^2+W^2) "
                     f"{summary['min_rw_separation_km'] * 1e3:.0f} m at day {summary['min_rw_separation_t_days']:.2f}, "
                     f"min range {summary['min_range_km']:.2f} km at day {summary['min_range_t_days']:.2f}")
    tl = summary.get("thrust_loss")
    if tl:
        lines.append(f"thrust loss ({tl['horizon_days']:g}-day horizon): worst min range {tl['worst_min_range_km']:.2f} km "
                     f"(start day {tl['worst_min_range_start_t_days']:.2f}), worst min sqrt(R^2+W^2) "
                     f"{tl['worst_min_rw_km'] * 1e3:.0f} m (start day {tl['worst_min_rw_start_t_days']:.2f})")
    return lines


def post_run(out: pathlib.Path, facts: dict, safety: bool = False) -> None:
    """OUT/summary.json and the report from one pass over the log (plots need the optional
    matplotlib; tables always); with ``safety`` (``epg run --safety``) also the thrust-loss
    analysis (``epg safety``), whose worst case joins the summary. Off by default: it re-propagates
    the truth model for ~340 spacecraft-days (~25 s CPU on the default run, ten times the rest of
    the post-run); ``epg safety OUT/log.mcap`` runs it later with the same result."""
    from tools.analysis import logdata
    from tools.analysis.report import write_report
    from tools.analysis.summary import dense_for, summarize

    log = str(out / "log.mcap")
    data = logdata.load(log)
    dense = dense_for(data)
    summary = summarize(data, dense)
    summary["wall_s"] = round(facts["wall_s"], 3)
    if safety and dense is not None:
        from tools.cli.commands.safety import run_analysis, write_outputs
        from tools.analysis.thrust_loss import summary_entry
        from tools.errors import InputError

        try:
            result, _, _ = run_analysis(log, 7.0, data=data, logged=dense)
        except (InputError, ValueError) as exc:  # e.g. no scenario in the manifest: the rest still stands
            print(f"epg run: thrust-loss analysis skipped: {exc}", file=sys.stderr)
            result = {"starts": []}
        if result["starts"]:
            write_outputs(data, result, out, out / "log.mcap")  # thrust_loss.csv and .png
            summary["thrust_loss"] = summary_entry(result)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"epg run: summary: {out / 'summary.json'}", file=sys.stderr)
    for line in headline(summary):
        print(f"  {line}", file=sys.stderr)
    page = write_report(log, out, data=data, summary=summary, dense=dense)
    print(f"epg run: report: {page}", file=sys.stderr)
