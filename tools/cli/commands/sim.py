"""`epg sim`: the truth simulator process (zenoh router, master of simulated time)."""
from tools.cli.runargs import add_scenario_args, load_credentials, load_scenario


def register(sub) -> None:
    p = sub.add_parser("sim", help="start the truth-simulator process (zenoh router, master of simulated time)")
    add_scenario_args(p)
    p.add_argument("--rejoin-timeout", type=float, default=0.0, metavar="S",
                   help="hold the clock up to S wall seconds for a lost flight or ground process to be started "
                        "again (it rebuilds itself from the recorder and rejoins); default 0: a lost one ends the run")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from tools.runtime.processes import run_sim
    from tools.runtime.zenoh_bus import check_env

    import math

    from tools.errors import InputError

    if not (math.isfinite(args.rejoin_timeout) and args.rejoin_timeout >= 0):
        raise InputError(f"--rejoin-timeout: must be >= 0 seconds, got {args.rejoin_timeout}")
    check_env()
    return run_sim(load_scenario(args, key=False), args.port, load_credentials(args), args.rejoin_timeout)
