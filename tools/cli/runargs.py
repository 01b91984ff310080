"""Command-line arguments shared by the run commands, and scenario loading for them."""
from __future__ import annotations

import socket

from interfaces import scenario as scenario_mod
from tools.errors import InputError

DEFAULT_PORT = 7447


def add_scenario_args(p, port: bool = True) -> None:
    p.add_argument("scenario", nargs="?", default=None,
                   help="scenario YAML file or name in scenarios/ (default: ep_gemini)")
    p.add_argument("--days", type=float, default=None, help="stop after N simulated days")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: the scenario's)")
    if port:
        p.add_argument("--port", type=int, default=DEFAULT_PORT,
                       help=f"zenoh router port on 127.0.0.1 (default {DEFAULT_PORT})")
        add_credentials_arg(p)


def add_credentials_arg(p) -> None:
    p.add_argument("--credentials", default=None, metavar="DIR",
                   help="bus credentials directory (DIR/bus-users.txt, mode 0600; epg run makes one per run); "
                        "default ~/.config/epg/bus/, created on first use")


def load_credentials(args):
    """The bus credentials of ``--credentials`` (or the per-user default); InputError (exit 2) on problems."""
    from tools.runtime import credentials

    try:
        return credentials.resolve(getattr(args, "credentials", None))
    except credentials.CredentialsError as exc:
        raise InputError(str(exc)) from None


def load_scenario(args):
    """Scenario from the arguments, with --days/--seed applied; InputError (exit 2) on problems."""

    try:
        path = scenario_mod.resolve(args.scenario)
        sc = scenario_mod.load(path, kind="mission")
        return sc.with_overrides(days=args.days, seed=args.seed)
    except scenario_mod.ScenarioError as exc:
        raise InputError(str(exc)) from None


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def checked_log(arg: str):
    """A log path from the command line that exists and opens as MCAP; InputError (exit 2) otherwise."""
    import pathlib

    from tools.runtime.mcap_io import read_metadata

    path = pathlib.Path(arg)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    try:
        read_metadata(str(path))
    except Exception as exc:  # noqa: BLE001 - any mcap failure is bad input here
        raise InputError(f"{path}: not a readable MCAP file ({exc})") from None
    return path
