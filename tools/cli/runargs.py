"""Command-line arguments shared by the run commands, and scenario loading for them."""
from __future__ import annotations

import argparse
import socket

from interfaces import scenario as scenario_mod
from tools.errors import InputError

DEFAULT_PORT = 7447


def port_arg(text: str, allow_zero: bool = False) -> int:
    """``--port``: a TCP port 1..65535 (0 = pick a free one, where the command allows it)."""
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a TCP port number, got {text!r}") from None
    lo = 0 if allow_zero else 1
    if not lo <= port <= 65535:
        raise argparse.ArgumentTypeError(f"must be a TCP port {lo}..65535, got {port}")
    return port


def port_or_free_arg(text: str) -> int:
    return port_arg(text, allow_zero=True)


def days_arg(text: str) -> float:
    """``--days``: simulated days within the scenario's duration bounds."""
    try:
        days = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of days, got {text!r}") from None
    try:
        scenario_mod.check_days(days, name="days")
    except scenario_mod.ScenarioError as exc:
        raise argparse.ArgumentTypeError(str(exc).split(": ", 1)[1]) from None
    return days


def count_arg(minimum: int):
    """An argparse type: a whole number >= ``minimum`` (counts of runs, repeats, hogs)."""
    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
        if n < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}, got {n}")
        return n
    return parse


def seed_arg(text: str) -> int:
    try:
        seed = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if not 0 <= seed <= 2**64 - 1:
        raise argparse.ArgumentTypeError(f"must be 0 .. 2**64-1, got {seed}")
    return seed


def add_scenario_args(p, port: bool = True) -> None:
    p.add_argument("scenario", nargs="?", default=None,
                   help="scenario name in scenarios/ (default: ep_gemini) or path to a YAML file")
    p.add_argument("--days", type=days_arg, default=None, help="stop after N simulated days")
    p.add_argument("--seed", type=seed_arg, default=None, help="random seed (default: the scenario's)")
    p.add_argument("--faults", default=None, metavar="PROFILE",
                   help="fault profile: a name in scenarios/faults/ or a YAML file with faults:/dispersions:")
    if port:
        p.add_argument("--port", type=port_arg, default=DEFAULT_PORT,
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


def load_scenario(args, *, key: bool = True):
    """Scenario from the arguments, with --days/--seed applied; InputError (exit 2) on problems.

    ``key``: also check up front that the uplink key loads (``$EPG_UPLINK_KEY`` or the key
    file), so a malformed key is one line naming its source, not a failure mid-run.
    """
    try:
        path = scenario_mod.resolve(args.scenario)
        sc = scenario_mod.load(path, kind="mission")
        if getattr(args, "faults", None):
            sc = with_fault_profile(sc, args.faults)
        seed = args.seed
        index = getattr(args, "campaign_index", None)
        if index is not None:   # a campaign's run K flies seed = campaign seed + K
            if index < 0:
                raise scenario_mod.ScenarioError(f"--campaign-index: must be >= 0, got {index}")
            seed = (sc.seed if seed is None else seed) + index
        sc = sc.with_overrides(days=args.days, seed=seed)
    except scenario_mod.ScenarioError as exc:
        raise InputError(str(exc)) from None
    if key:
        check_uplink_key(sc)
    return sc


def check_uplink_key(sc) -> None:
    """The uplink key of the scenario loads; InputError naming the variable or the file otherwise."""
    from interfaces.keys import load_uplink_key

    up = sc.config.ground.uplink
    try:
        load_uplink_key(env_var=up.key_env, key_file=up.key_file)
    except (OSError, ValueError) as exc:
        raise InputError(str(exc).replace("\n", " ")) from None


def fault_profile_path(name: str):
    """A fault profile argument: a YAML path, or a name in scenarios/faults/ (with or without .yaml)."""
    import pathlib

    from interfaces.scenario_config import NAME_RE, one_line

    folder = scenario_mod.default_path().parent / "faults"
    known = ", ".join(sorted(q.stem for q in folder.glob("*.yaml")))
    shown = one_line(name, 80)
    if "/" in name or "\\" in name or name.endswith((".yaml", ".yml")):   # a path, given as a path
        p = pathlib.Path(name)
        if p.is_file():
            return p
        stem = name[: name.rfind(".")]
        if "/" in name or "\\" in name or not NAME_RE.fullmatch(stem) or ".." in stem:
            raise scenario_mod.ScenarioError(f"--faults {shown}: no such fault profile file (shipped ones: {known})")
        name = stem
    if not NAME_RE.fullmatch(name) or ".." in name:   # a name never reaches outside scenarios/faults/
        raise scenario_mod.ScenarioError(f"--faults {shown}: not a fault profile name nor a path to a .yaml file")
    shipped = folder / f"{name}.yaml"
    if shipped.is_file():
        return shipped
    raise scenario_mod.ScenarioError(f"--faults {shown}: no such fault profile (shipped ones: {known})")


def with_fault_profile(sc, name: str):
    """The scenario with a fault profile's ``faults:``/``dispersions:`` appended to its text (the
    text stays the exact scenario that runs: the manifest stores it, replay re-parses it)."""
    path = fault_profile_path(name)
    text, raw = scenario_mod.read_yaml_file(path)    # the scenario's checks and one-line errors
    if not isinstance(raw, dict) or not raw or set(raw) - {"faults", "dispersions"}:
        raise scenario_mod.ScenarioError(f"{path}: a fault profile holds only faults: and/or dispersions:, "
                                         f"got {sorted(raw) if isinstance(raw, dict) else raw!r}")
    from interfaces import faults as faults_mod

    faults_mod.parse_faults(raw.get("faults"), str(path), scenario_mod.ScenarioError)   # errors name the profile
    faults_mod.parse_dispersions(raw.get("dispersions"), str(path), scenario_mod.ScenarioError)
    clash = sorted(k for k in raw if k in sc.data)
    if clash:
        raise scenario_mod.ScenarioError(f"{path}: {clash[0]}: the scenario {sc.path} already has this section")
    merged = f"{sc.text.rstrip()}\n\n# ---- fault profile {path.name} (epg --faults {name}) ----\n{text}"
    return scenario_mod.parse(merged, f"{sc.path}+{path.name}", kind="mission")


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
        why = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__   # EndOfFile has no text
        raise InputError(f"{path}: not a readable MCAP file ({why})") from None
    return path
