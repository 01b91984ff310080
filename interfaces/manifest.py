"""Run manifest: what is needed to reproduce a run (stored as MCAP metadata)."""
from __future__ import annotations

import importlib.metadata
import pathlib
import platform
import subprocess
import sys

from interfaces.codec import FORMAT_VERSION

PACKAGES = ("epgemini", "numpy", "scipy", "eclipse-zenoh", "mcap", "pyyaml", "pyerfa", "pymsis", "numba", "msgspec")


def git_revision() -> str:
    root = pathlib.Path(__file__).resolve().parent.parent
    try:
        rev = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=5).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return (rev + ("+dirty" if dirty else "")) if rev else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def package_versions() -> dict[str, str]:
    out = {}
    for name in PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def build(scenario, command_line: list[str] | None = None, mode: str = "zenoh", extra: dict | None = None) -> dict[str, str]:
    """Manifest of a run: scenario text, seed, epoch, git revision, versions, command line."""
    import json

    m = {
        "scenario_name": scenario.name,
        "scenario_path": scenario.path,
        "scenario_text": scenario.text,
        "seed": str(scenario.seed),
        "epoch_ns": str(scenario.epoch_ns),
        "end_ns": str(scenario.end_ns),
        "git_revision": git_revision(),
        "package_versions": json.dumps(package_versions(), sort_keys=True),
        "python": platform.python_version(),
        "command_line": json.dumps(command_line if command_line is not None else sys.argv),
        "mode": mode,
        "payload_format": str(FORMAT_VERSION),  # interfaces.codec: how the payload bytes are written
    }
    up = scenario.config.ground.uplink if scenario.kind == "mission" else None
    if up is not None:  # key id and fingerprint only: a replay can check it holds the right key; the key never lands here
        from interfaces.keys import key_fingerprint, load_uplink_key

        m["uplink_key_id"] = up.key_id
        m["uplink_key_fingerprint"] = key_fingerprint(load_uplink_key(env_var=up.key_env, key_file=up.key_file))
    if scenario.kind == "mission":
        from interfaces.faults import manifest_entries  # issue 11: drawn dispersions and faults

        m.update(manifest_entries(scenario))
    for k, v in (extra or {}).items():
        m[k] = v if isinstance(v, str) else json.dumps(v)
    return m
