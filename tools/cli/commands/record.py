"""`epg record`: record every epg/** message of a run into one MCAP file."""
import json
import pathlib

from tools.cli.runargs import add_scenario_args, load_credentials, load_scenario


def register(sub) -> None:
    p = sub.add_parser("record", help="record every epg/** message into MCAP (zenoh client of the sim)")
    add_scenario_args(p)
    p.add_argument("--out", default="log.mcap", help="MCAP file to write (default log.mcap)")
    p.add_argument("--history", action="store_true",
                   help="keep in memory what a restarted flight or ground needs to rejoin (with epg sim "
                        "--rejoin-timeout; about the log's size without the truth)")
    p.add_argument("--cmdline", default=None, help=argparse_hidden())
    p.set_defaults(func=_run)


def argparse_hidden():
    import argparse

    return argparse.SUPPRESS


def _run(args) -> int:
    from interfaces import manifest
    from tools.runtime.processes import run_recorder

    sc = load_scenario(args)
    creds = load_credentials(args)
    cmd = json.loads(args.cmdline) if args.cmdline else None
    pathlib.Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    return run_recorder(sc, args.port, args.out, manifest.build(sc, cmd, mode="zenoh"), creds, args.history)
