"""The truth component: its messages do not depend on the grant schedule (only on commands)."""
import pytest

from interfaces import scenario
from interfaces.messages import ThrustCommandMsg
from tools import composition

SHORT = scenario.default_path().parent / "short_setup.yaml"
HOUR = 3600 * 10**9


@pytest.fixture(scope="module")
def sc():
    return scenario.load(SHORT)


def _fly(sc, grants, command=None, command_at=None, precompute=True):
    sim = composition.build_sim(sc)
    out = []
    for t in grants:
        if command is not None and t == command_at:
            sim.on_message(command)
        out += sim.advance_to(t)
        if precompute:
            sim.precompute(grants[-1])
    return out


def _burn(sc, sent_ns, start_ns):
    return ThrustCommandMsg(sent_ns, 1, start_ns, start_ns + 600 * 10**9, "S", 1, 0.006, "u_cor")


def test_same_messages_whatever_the_grant_times(sc):
    e = sc.epoch_ns
    coarse = [e, e + 3 * HOUR]
    fine = [e + k * 7 * 60 * 10**9 for k in range(0, 26)] + [e + 3 * HOUR]
    a = _fly(sc, coarse, precompute=False)
    b = _fly(sc, fine, precompute=True)
    assert a == b and len(a) > 500


def test_a_command_for_a_time_already_integrated_rolls_back_to_the_same_truth(sc):
    e = sc.epoch_ns
    end = e + 4 * HOUR
    # Known before anything was integrated past its start ...
    early = _fly(sc, [e, e + 30 * 60 * 10**9, end], _burn(sc, e, e + 100 * 60 * 10**9), e, precompute=False)
    # ... or received after the simulator had integrated ahead past the start (rollback).
    late = _fly(sc, [e, e + 30 * 60 * 10**9, end], _burn(sc, e + 30 * 60 * 10**9, e + 100 * 60 * 10**9),
                e + 30 * 60 * 10**9, precompute=True)
    strip = [m for m in early if type(m).__name__ != "ThrusterEventMsg"]
    assert strip == [m for m in late if type(m).__name__ != "ThrusterEventMsg"]
    kinds = [m.kind for m in late if type(m).__name__ == "ThrusterEventMsg"]
    assert kinds == ["accepted", "started", "stopped"]
