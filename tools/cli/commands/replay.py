"""`epg replay LOG.mcap`: republish a log on zenoh, or `--verify` a component against it."""
from __future__ import annotations

import pathlib
import sys
import threading

from tools.cli.runargs import DEFAULT_PORT, add_credentials_arg, port_arg
from tools.errors import InputError


def register(sub) -> None:
    p = sub.add_parser("replay", help="republish a log on zenoh in simulated-time order, or --verify a component")
    p.add_argument("log", help="MCAP file")
    pace = p.add_mutually_exclusive_group()
    pace.add_argument("--rate", type=float, default=None,
                      help="pace at X times real time (simulated seconds per wall second)")
    pace.add_argument("--fast", action="store_true", help="as fast as subscribers take it (the default)")
    p.add_argument("--start", default=None, help="first simulated time: ISO UTC or offset from the epoch (+2d, +3h)")
    p.add_argument("--end", default=None, help="last simulated time: ISO UTC or offset from the epoch (+5d)")
    p.add_argument("--topics", nargs="+", default=None, metavar="KEYEXPR",
                   help="only topics matching these zenoh key expressions (e.g. 'epg/sim/**' epg/flight/telemetry)")
    p.add_argument("--loop", action="store_true", help="start again at the end (until interrupted)")
    p.add_argument("--port", type=port_arg, default=DEFAULT_PORT,
                   help=f"zenoh port on 127.0.0.1 (default {DEFAULT_PORT}): listen as router, or --connect to it")
    p.add_argument("--connect", action="store_true", help="be a zenoh client of a router on --port (default: router)")
    p.add_argument("--wait-for", nargs="+", default=None, metavar="NAME",
                   help="wait for these processes (liveliness epg/alive/NAME) before replaying, and until they "
                        "leave (at most 60 s) before closing")
    p.add_argument("--name", default="sim",
                   help="liveliness name announced (default sim: the replay stands in for the simulator, so a "
                        "live epg flight / epg ground starts on it)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_credentials_arg(p)
    p.add_argument("--verify", action="store_true",
                   help="re-fly a fresh component against the recorded inputs and compare every output")
    p.add_argument("--component", choices=("flight", "ground"), action="append", default=None,
                   help="with --verify: which component (default both; repeatable)")
    p.set_defaults(func=_run)


def _check_log(path: pathlib.Path) -> None:
    from tools.cli.runargs import checked_log

    checked_log(str(path))


def _run(args) -> int:
    path = pathlib.Path(args.log)
    _check_log(path)
    if args.verify:
        return _verify(args, path)
    return _replay(args, path)


def _verify(args, path: pathlib.Path) -> int:
    from tools.runtime.replay import ComponentCrashed, KeyUnavailable, LogError, verify

    status = 0
    for name in args.component or ["flight", "ground"]:
        try:
            r = verify(str(path), name)
        except KeyUnavailable as exc:
            print(f"epg replay --verify {name}: cannot verify: {exc}", file=sys.stderr)
            return 2
        except LogError as exc:
            raise InputError(f"{path}: {exc}") from None
        except ComponentCrashed as exc:
            print(f"epg replay --verify {name}: FAILED: {exc}", file=sys.stderr)
            status = 1
            continue
        head = (f"{name}: {r.grants} grants, {r.inputs} recorded inputs fed, "
                f"{r.outputs_recorded} recorded / {r.outputs_new} new outputs")
        if r.note:
            print(f"epg replay --verify {name}: note: {r.note}", file=sys.stderr)
        if r.ok:
            print(f"epg replay --verify {head}: identical")
        else:
            print(f"epg replay --verify {head}: {r.n_differences} differ; first difference:\n"
                  f"  {r.difference.describe()}")
            status = 1
    return status


def _replay(args, path: pathlib.Path) -> int:
    from tools.runtime.mcap_io import read_metadata, summary_counts
    from tools.cli.progress import ProgressBar
    from tools.runtime.replay import log_epoch_ns, parse_time, republish, selected
    from tools.runtime.zenoh_bus import ZenohBus

    if args.rate is not None and not args.rate > 0:
        raise InputError(f"--rate: must be > 0, got {args.rate}")
    from tools.cli.runargs import load_credentials

    creds = load_credentials(args)
    man = read_metadata(str(path)).get("manifest", {})
    epoch = log_epoch_ns(man, None)
    try:
        start = parse_time(args.start, epoch)
        end = parse_time(args.end, epoch)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    from tools.runtime.replay import LogError, check_schemas

    try:
        check_schemas(str(path), args.topics or None)
    except LogError as exc:
        raise InputError(f"{path}: {exc}") from None
    lo = start if start is not None else epoch
    hi = end if end is not None else int(man.get("end_ns", lo))
    days = max(hi - lo, 1) / 86400e9
    total = sum(n for t, n in summary_counts(str(path)).items())
    mode = "client" if args.connect else "router"
    where = f"tcp/127.0.0.1:{args.port}"
    print(f"epg replay: {path} ({total} messages) as zenoh {mode} on {where}, "
          f"{'x' + format(args.rate, 'g') + ' real time' if args.rate else 'as fast as possible'}", file=sys.stderr)
    with ZenohBus(args.name, mode, args.port, creds) as bus:
        bus.announce()
        names = set(args.wait_for or ())
        gone = threading.Event()
        if names:
            bus.watch_alive(lambda who: gone.set() if not (names & bus.alive()) else None)
            missing = set(args.wait_for)
            while missing:
                missing = bus.wait_alive(set(args.wait_for), timeout_s=5.0)
                if missing:
                    print(f"epg replay: waiting for {', '.join(sorted(missing))} on {where}", file=sys.stderr)
        while True:
            bar = None if args.quiet else ProgressBar(days, "epg replay")
            cb = None if bar is None else (lambda st: bar.update((st.last_ns - lo) / 86400e9, st.grants))
            st = republish(selected(str(path), args.topics, start, end), bus.publish, rate=args.rate, progress=cb)
            if bar:
                bar.close()
            print(f"epg replay: {st.messages} messages ({st.grants} grants) in {st.wall_s:.2f} s wall "
                  f"({st.messages / max(st.wall_s, 1e-9):,.0f} msg/s)", file=sys.stderr)
            if not args.loop or st.messages == 0:
                break
        if names & bus.alive():
            gone.wait(60.0)  # let the followers drain what was sent before the session closes
    return 0
