"""The `epg` command line.

Each sub-command lives in its own module under `tools/cli/commands/` and exposes
``register(subparsers)``; this file only discovers them, so adding a command never
touches another one. Exit codes: 0 success, 1 a check failed, 2 bad input.
"""
from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys

import tools.cli.commands as _commands


from tools.errors import InputError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="epg", description="EP-Gemini flight-software prototype: simulate, fly, record, replay, report.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(_commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"tools.cli.commands.{info.name}")
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    if os.environ.get("EPG_TIMING_DIR"):  # `epg bench mission`: where the time goes (tools/runtime/timing.py)
        from tools.runtime import timing

        timing.install(args.command, in_process=bool(getattr(args, "in_process", False)))
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"epg {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"epg {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into head & co.: not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


