"""`epg campaign SCENARIO --runs N`: a Monte Carlo campaign of whole missions on Dask (issue 11)."""
from __future__ import annotations

import pathlib
import sys
import time

from tools.cli.runargs import days_arg, load_scenario, seed_arg
from tools.errors import InputError


def register(sub) -> None:
    p = sub.add_parser("campaign", help="Monte Carlo campaign: N whole missions (dispersions, faults) on Dask")
    p.add_argument("scenario", nargs="?", default=None,
                   help="scenario name in scenarios/ (default: ep_gemini) or path to a YAML file")
    p.add_argument("--runs", type=int, required=True, help="number of runs (indices 0..N-1)")
    p.add_argument("--faults", default=None, metavar="PROFILE", help="fault profile (scenarios/faults/NAME.yaml)")
    p.add_argument("--seed", type=seed_arg, default=None, help="campaign seed (default: the scenario's); run K flies seed + K")
    p.add_argument("--days", type=days_arg, default=None, help="stop each run after N simulated days")
    grp = p.add_mutually_exclusive_group()
    grp.add_argument("--workers", type=int, default=None,
                     help="worker processes of the embedded Dask LocalCluster (default: one per core)")
    grp.add_argument("--scheduler", default=None, metavar="tcp://HOST:8786",
                     help="submit to this existing Dask scheduler instead")
    p.add_argument("--out", default=None, help="campaign folder (default runs/campaign-<scenario>[-<faults>]-s<seed>)")
    p.add_argument("--keep-logs", action="store_true", help="keep every run's log.mcap (default: the worst runs' only)")
    p.add_argument("--retry-failed", action="store_true", help="fly failed and crashed runs again")
    p.add_argument("--no-report", action="store_true", help="skip campaign.html and the plots")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.set_defaults(func=_campaign)


class CampaignProgress:
    """Runs done, failures and ETA on one line (wall clock for display only)."""

    def __init__(self, stream=None) -> None:
        self.stream = stream or sys.stderr
        self.t0 = time.monotonic()
        self.first_done: int | None = None
        self.tty = getattr(self.stream, "isatty", lambda: False)()

    def __call__(self, done: int, failed: int, total: int) -> None:
        if self.first_done is None:
            self.first_done = done
        wall = time.monotonic() - self.t0
        flown = done - self.first_done
        eta = f"ETA {wall / flown * (total - done) / 60:.1f} min" if flown else "ETA -"
        width = 30
        n = int(width * done / max(total, 1))
        line = (f"epg campaign [{'#' * n}{'-' * (width - n)}] {done}/{total} runs, {failed} failed, "
                f"{wall / 60:.1f} min, {eta}")
        self.stream.write(("\r" + line) if self.tty else line + "\n")
        if self.tty and done == total:
            self.stream.write("\n")
        self.stream.flush()


def _campaign(args) -> int:
    from tools.runtime import campaign as camp

    if args.runs < 1:
        raise InputError(f"--runs: must be >= 1, got {args.runs}")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers: must be >= 1, got {args.workers}")
    sc = load_scenario(args)           # --days, --seed, --faults applied (validated here, once)
    seed = sc.seed
    name = sc.name + (f"-{pathlib.Path(args.faults).stem}" if args.faults else "")
    out = pathlib.Path(args.out) if args.out else pathlib.Path("runs") / f"campaign-{name}-s{seed}"
    spec = camp.make_spec(sc, args.scenario or "ep_gemini", seed, args.days, args.faults)
    where = args.scheduler or f"embedded LocalCluster, {args.workers or 'one worker per core'}"
    print(f"epg campaign: {sc.name}, {args.runs} runs, seeds {seed}..{seed + args.runs - 1}"
          f"{', faults ' + args.faults if args.faults else ''} on Dask ({where}) -> {out}/", file=sys.stderr)
    wall0 = time.monotonic()
    try:
        rows = camp.run_campaign(spec, out, args.runs, workers=args.workers, scheduler=args.scheduler,
                                 keep_logs=args.keep_logs, retry_failed=args.retry_failed,
                                 progress=None if args.quiet else CampaignProgress(),
                                 announce=None if args.quiet else lambda s: print(s, file=sys.stderr))
    except camp.CampaignError as exc:
        raise InputError(str(exc)) from None
    wall = time.monotonic() - wall0
    paths = camp.write_results(out, rows)
    from tools.analysis.campaign_report import headline_table, write_campaign_report

    for line in headline_table(rows, wall):
        print(f"  {line}", file=sys.stderr)
    print(f"epg campaign: results: {', '.join(map(str, paths))}", file=sys.stderr)
    if not args.no_report:
        page = write_campaign_report(out, rows, spec, wall)
        print(f"epg campaign: report: {page}", file=sys.stderr)
    return 0 if all(r.get("status") == "ok" for r in rows) else 1
