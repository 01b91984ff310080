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
    """The epg command line. From a real command line (``argv`` None: the ``epg`` script,
    ``python -m tools.cli``) a process that loaded zenoh ends through :func:`exit_past_zenoh`."""
    rc = _run(argv)
    return rc if argv is not None else exit_past_zenoh(rc)


def exit_past_zenoh(rc: int) -> int:
    """End a process that used zenoh without running interpreter finalisation.

    A Python thread still inside a zenoh call when the interpreter finalises (a client's
    open that had not reached the router yet, a callback in flight) is unwound by
    ``pthread_exit`` through Rust frames, and glibc aborts the whole process: "FATAL:
    exception not rethrown", exit -6, *after* the command finished and wrote everything
    (seen on a loaded machine at the end of `epg run`, so at random in CI). The command's
    files are closed by then (logs, manifest, summary: every writer closes its own), so
    the process runs the atexit handlers (as a normal exit would), flushes standard output
    and error, shuts logging down, and leaves with ``os._exit(rc)``: same exit code, no finalisation. Without zenoh loaded it returns
    ``rc`` for a normal exit."""
    if "zenoh" not in sys.modules:
        return rc
    import atexit
    import logging

    atexit._run_exitfuncs()        # what a normal exit runs first (e.g. the bench timers' dump)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):   # closed or broken pipe: nothing more to say
            pass
    logging.shutdown()
    os._exit(rc)


class _SlowStop:
    """Ctrl-C raises KeyboardInterrupt as usual; if the command has not stopped a second later
    (a step that ends first: the truth's worker thread compiling its kernels on a checkout's
    first run takes up to ~20 s), one line says why it is still running."""

    DELAY_S = 1.0

    def __init__(self, command: str) -> None:
        self.command, self.timer, self.installed = command, None, False

    def __call__(self, signum, frame) -> None:
        import threading

        if self.timer is None:
            self.timer = threading.Timer(self.DELAY_S, self._say)
            self.timer.daemon = True
            self.timer.start()
        raise KeyboardInterrupt

    def _say(self) -> None:
        print(f"epg {self.command}: interrupted; stopping once the step in progress ends (on a checkout's "
              f"first run its numba kernels may be compiling: up to ~20 s)", file=sys.stderr, flush=True)

    def cancel(self) -> None:
        if self.timer is not None:
            self.timer.cancel()

    def uninstall(self) -> None:
        """Put Python's own SIGINT handler back (a command run by ``main`` inside another
        program, e.g. a test, leaves it as it found it)."""
        import signal

        if self.installed:
            signal.signal(signal.SIGINT, signal.default_int_handler)
            self.installed = False


def _say_when_stopping_is_slow(command: str) -> _SlowStop:
    """Install :class:`_SlowStop` for SIGINT where Python's own handler is in place (not where
    SIGINT is ignored, e.g. a background job of a non-interactive shell, nor off the main thread)."""
    import signal
    import threading

    stop = _SlowStop(command)
    if threading.current_thread() is threading.main_thread() and \
            signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, stop)
        stop.installed = True
    return stop


def _run(argv: list[str] | None) -> int:
    parser = build_parser(only=_command_of(sys.argv[1:] if argv is None else argv))
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    if os.environ.get("EPG_TIMING_DIR"):  # `epg bench mission`: where the time goes (tools/runtime/timing.py)
        from tools.runtime import timing

        timing.install(args.command, in_process=bool(getattr(args, "in_process", False)))
    slow_stop = _say_when_stopping_is_slow(args.command)
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"epg {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        slow_stop.cancel()
        print(f"epg {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into head & co.: not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        slow_stop.uninstall()


