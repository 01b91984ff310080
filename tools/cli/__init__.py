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


class OneLineParser(argparse.ArgumentParser):
    """Argument errors as one line on stderr (exit 2), like every other bad input."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser of every sub-command, or of ``only`` (a command module's name) alone:
    a process started for one command imports that command's module only (start-up)."""
    parser = OneLineParser(
        prog="epg", description="EP-Gemini flight-software prototype: simulate, fly, record, replay, report.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(_commands.__path__), key=lambda m: m.name):
        if only is not None and info.name != only:
            continue
        module = importlib.import_module(f"tools.cli.commands.{info.name}")
        module.register(sub)
    return parser


def _command_of(argv: list[str]) -> str | None:
    """The sub-command named first on the command line, if it is one (module name = command name)."""
    first = argv[0] if argv else None
    names = {info.name for info in pkgutil.iter_modules(_commands.__path__)}
    return first if first in names else None


def main(argv: list[str] | None = None) -> int:
    parser = build_parser(only=_command_of(sys.argv[1:] if argv is None else argv))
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


