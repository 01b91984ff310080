"""Every process entry point turns a session that cannot open (no router, credentials refused)
into one line on stderr and exit code 1, never a traceback (tools.runtime.processes)."""
import pytest

from interfaces import scenario
from tools.runtime import processes
from tools.runtime.zenoh_bus import BusRefused


class _RefusedBus:
    def __init__(self, *args, **kwargs):
        raise BusRefused("could not open a zenoh session to tcp/127.0.0.1:1")


@pytest.fixture
def refused(monkeypatch):
    monkeypatch.setattr(processes, "ZenohBus", _RefusedBus)
    monkeypatch.setattr(processes, "StopSignal", lambda: None)   # (no signal handlers in the test process)
    return scenario.load(scenario.default_path())


@pytest.mark.parametrize("name, call", [
    ("sim", lambda sc, tmp: processes.run_sim(sc, 1)),
    ("flight", lambda sc, tmp: processes.run_participant("flight", sc, 1)),
    ("ground", lambda sc, tmp: processes.run_participant("ground", sc, 1)),
    ("recorder", lambda sc, tmp: processes.run_recorder(sc, 1, str(tmp / "log.mcap"), {})),
])
def test_a_refused_session_is_one_line_and_exit_1(refused, tmp_path, capsys, name, call):
    assert call(refused, tmp_path) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"epg {name}: could not open a zenoh session"), err
