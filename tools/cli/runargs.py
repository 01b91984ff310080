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
    p.add_argument("--faults", default=None, metavar="PROFILE",
                   help="fault profile: a name in scenarios/faults/ or a YAML file with faults:/dispersions:")
    if port:
        p.add_argument("--port", type=int, default=DEFAULT_PORT,
                       help=f"zenoh router port on 127.0.0.1 (default {DEFAULT_PORT})")


def load_scenario(args):
    """Scenario from the arguments, with --days/--seed applied; InputError (exit 2) on problems."""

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
        return sc.with_overrides(days=args.days, seed=seed)
    except scenario_mod.ScenarioError as exc:
        raise InputError(str(exc)) from None


def fault_profile_path(name: str):
    """A fault profile argument: a YAML path, or a name in scenarios/faults/ (with or without .yaml)."""
    import pathlib

    p = pathlib.Path(name)
    if p.is_file():
        return p
    folder = scenario_mod.default_path().parent / "faults"
    shipped = folder / (name if name.endswith(".yaml") else name + ".yaml")
    if shipped.is_file():
        return shipped
    known = ", ".join(sorted(q.stem for q in folder.glob("*.yaml")))
    raise scenario_mod.ScenarioError(f"--faults {name}: no such fault profile (shipped ones: {known})")


def with_fault_profile(sc, name: str):
    """The scenario with a fault profile's ``faults:``/``dispersions:`` appended to its text (the
    text stays the exact scenario that runs: the manifest stores it, replay re-parses it)."""
    import yaml

    path = fault_profile_path(name)
    try:
        text = path.read_text()
        raw = yaml.safe_load(text)
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise scenario_mod.ScenarioError(f"{path}: cannot read the fault profile ({exc})") from None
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
        raise InputError(f"{path}: not a readable MCAP file ({exc})") from None
    return path
