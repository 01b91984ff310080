"""Ctrl-C on a command that cannot stop at once (tools.cli._SlowStop): KeyboardInterrupt is
raised as usual, and only if the command is still running a moment later one line says why;
a command that stops in time says nothing more than "interrupted"."""
from __future__ import annotations

import signal
import time

import pytest

from tools import cli


def test_a_slow_stop_is_explained_once(monkeypatch, capsys):
    monkeypatch.setattr(cli._SlowStop, "DELAY_S", 0.05)
    stop = cli._SlowStop("run")
    for _ in range(2):                      # a second Ctrl-C: still one line
        with pytest.raises(KeyboardInterrupt):
            stop(signal.SIGINT, None)
    time.sleep(0.3)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("epg run: interrupted; stopping once the step in progress ends")


def test_a_prompt_stop_says_nothing_more(monkeypatch, capsys):
    monkeypatch.setattr(cli._SlowStop, "DELAY_S", 0.2)
    stop = cli._SlowStop("run")
    with pytest.raises(KeyboardInterrupt):
        stop(signal.SIGINT, None)
    stop.cancel()
    time.sleep(0.4)
    assert capsys.readouterr().err == ""


def test_not_installed_where_sigint_is_ignored():
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        cli._say_when_stopping_is_slow("run")
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, old)


def test_a_command_leaves_the_handler_as_it_found_it():
    """(Python's own handler set first: pytest started as a background job of a non-interactive
    shell inherits SIGINT ignored, where the handler is rightly not installed.)"""
    seen = []
    real = cli._SlowStop.uninstall
    def uninstall(self):
        seen.append(signal.getsignal(signal.SIGINT))   # installed while the command ran
        real(self)
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(cli._SlowStop, "uninstall", uninstall)
            assert cli.main(["bench", "--list"]) == 0
        assert isinstance(seen[0], cli._SlowStop)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, old)
