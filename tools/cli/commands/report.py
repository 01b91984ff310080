"""`epg report LOG.mcap [--out DIR] [--foxglove OUT.mcap]`: plots, HTML page, Foxglove copy."""
from __future__ import annotations

import importlib.util
import pathlib
import sys
from tools.errors import InputError


def register(sub) -> None:
    p = sub.add_parser("report", help="plots (PNG) and a self-contained HTML page of a log; --foxglove copy")
    p.add_argument("log", help="MCAP file")
    p.add_argument("--out", default=None, help="output directory (default: the log's directory)")
    p.add_argument("--foxglove", default=None, metavar="OUT.mcap",
                   help="also write a copy of the log with foxglove.PoseInFrame / PosesInFrame channels "
                        "of the relative trajectory (frame target_rsw)")
    p.add_argument("--no-plots", action="store_true", help="only the --foxglove copy")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from tools.cli.runargs import checked_log

    path = checked_log(args.log)
    from tools.analysis import report

    status = 0
    if args.foxglove:
        try:
            n = report.write_foxglove(str(path), args.foxglove)
        except ValueError as exc:
            raise InputError(f"--foxglove: {exc}") from None
        print(f"epg report: Foxglove copy {args.foxglove}: {n['copied']} messages copied, {n['foxglove']} on "
              f"{report.FOXGLOVE_POSE_TOPIC} and {report.FOXGLOVE_PATH_TOPIC}", file=sys.stderr)
    if not args.no_plots:
        out = pathlib.Path(args.out) if args.out else path.parent
        page = report.write_report(str(path), out)
        print(f"epg report: {page}")
        if importlib.util.find_spec("matplotlib") is None:
            status = 1  # the page has the tables only; write_report said why
    return status
