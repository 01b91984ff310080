"""`epg run [SCENARIO]`: run a whole scenario end to end and write OUT/log.mcap (+ summary, report)."""
from __future__ import annotations

import datetime as _dt
import json
import pathlib
import sys

from tools.cli.runargs import add_scenario_args, free_port, load_scenario


def register(sub) -> None:
    p = sub.add_parser("run", help="run a scenario end to end (sim, flight, ground, recorder as processes)")
    add_scenario_args(p, port=False)
    p.add_argument("--out", default=None, help="output directory (default runs/<scenario>-<time>/)")
    p.add_argument("--in-process", action="store_true",
                   help="run the same components in one process over the in-memory bus")
    p.add_argument("--port", type=int, default=0, help="zenoh router port (default: a free one)")
    p.add_argument("--no-report", action="store_true", help="skip the summary and plots at the end")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--campaign-index", type=int, default=None, metavar="K",
                   help="re-fly run K of a campaign: seed = --seed (the campaign seed) + K")
    p.set_defaults(func=_run)


def default_out(name: str) -> pathlib.Path:
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")  # a file name, not simulation logic
    return pathlib.Path("runs") / f"{name}-{stamp}"


def _run(args) -> int:
    sc = load_scenario(args)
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
            return 1
    log = out / "log.mcap"
    loop = f", first to last grant {facts['loop_wall_s']:.1f} s" if facts.get("loop_wall_s") else ""
    print(f"epg run: done in {facts['wall_s']:.1f} s wall ({days * 86400 / max(facts['wall_s'], 1e-9):,.0f}x real "
          f"time, {facts['steps']} grants{loop}); log: {log}", file=sys.stderr)
    if not args.no_report:
        post_run(out, facts)
    return 0


def headline(summary: dict) -> list[str]:
    """The mission result in three lines, beside the paper's (AAS 23-296)."""
    if not summary.get("ellipse_established"):
        phases = ", ".join(f"{p} until day {d:.1f}" for p, d in (summary.get("phase_end_days") or {}).items())
        return [f"safety ellipse not established (yet): {phases or 'no phase change'}; "
                f"dV {summary.get('total_dv_mps', 0.0):.2f} m/s"]
    e = summary.get("ellipse_km") or {}
    return [
        f"safety ellipse established after a {summary['rpo_days']:.1f}-day RPO (paper: 41 d)",
        f"dV {summary['total_dv_mps']:.2f} m/s (paper: 29.4 m/s of 67.5)",
        "ellipse R x A x C " + " x ".join(f"{e.get(k, float('nan')):.1f}" for k in ("radial", "along_track", "cross_track"))
        + " km (paper: 14 x 27 x 8; ideal 13.9 x 27.7 x 4.8)",
    ]


def post_run(out: pathlib.Path, facts: dict) -> None:
    """OUT/summary.json and the report (plots need the optional matplotlib; tables always)."""
    from tools.analysis.report import write_report
    from tools.analysis.summary import compute_summary

    summary = compute_summary(str(out / "log.mcap"))
    summary["wall_s"] = round(facts["wall_s"], 3)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"epg run: summary: {out / 'summary.json'}", file=sys.stderr)
    for line in headline(summary):
        print(f"  {line}", file=sys.stderr)
    page = write_report(str(out / "log.mcap"), out)
    print(f"epg run: report: {page}", file=sys.stderr)
