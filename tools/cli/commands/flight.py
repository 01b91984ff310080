"""`epg flight`: the chaser's onboard flight-software process."""
from tools.cli.runargs import add_scenario_args, load_credentials, load_scenario


def register(sub) -> None:
    p = sub.add_parser("flight", help="start the flight-software process (zenoh client of the sim)")
    add_scenario_args(p)
    p.set_defaults(func=_run)


def _run(args) -> int:
    from tools.runtime.processes import run_participant

    return run_participant("flight", load_scenario(args), args.port, load_credentials(args))
