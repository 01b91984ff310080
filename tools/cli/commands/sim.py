"""`epg sim`: the truth simulator process (zenoh router, master of simulated time)."""
from tools.cli.runargs import add_scenario_args, load_credentials, load_scenario


def register(sub) -> None:
    p = sub.add_parser("sim", help="start the truth-simulator process (zenoh router, master of simulated time)")
    add_scenario_args(p)
    p.set_defaults(func=_run)


def _run(args) -> int:
    from tools.runtime.processes import run_sim

    return run_sim(load_scenario(args), args.port, load_credentials(args))
