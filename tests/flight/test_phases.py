"""Phase machine: forward-only edges of the paper's framework, each with a reason."""
import math

import pytest

from flight import phases
from flight.phases import Phase, PhaseMachine


def test_forward_sequence_emits_phase_changes():
    m = PhaseMachine(0)
    order = [Phase.RAAN, Phase.APPROACH, Phase.ELLIPSE_SETUP, Phase.CIRCUMNAVIGATION]
    for k, p in enumerate(order, 1):
        msg = m.go(p, k, f"reason {k}")
        assert msg.to_phase == p.value and msg.reason == f"reason {k}" and msg.t_ns == k
    assert not m.may_fire


def test_skipping_or_going_back_is_refused():
    m = PhaseMachine(0)
    with pytest.raises(ValueError):
        m.go(Phase.ELLIPSE_SETUP, 1, "skip")
    m.go(Phase.RAAN, 1, "ok")
    with pytest.raises(ValueError):
        m.go(Phase.COMMISSIONING, 2, "back")


def test_firing_only_in_rpo_phases():
    m = PhaseMachine(0)
    assert not m.may_fire
    m.go(Phase.RAAN, 1, "x")
    assert m.may_fire


def test_commissioning_needs_time_and_fresh_data():
    day = 86400
    assert phases.commissioning_done(29 * day * 10**9, 0, 30 * day, True) is None
    assert phases.commissioning_done(30 * day * 10**9, 0, 30 * day, False) is None
    assert phases.commissioning_done(30 * day * 10**9, 0, 30 * day, True)


def test_approach_ends_inside_distance_with_da_at_goal():
    assert phases.approach_done(-49e3, 3.0, 50e3, 10.0)
    assert phases.approach_done(-51e3, 3.0, 50e3, 10.0) is None
    assert phases.approach_done(-20e3, 30.0, 50e3, 10.0) is None


def test_setup_ends_only_with_every_condition():
    tol = dict(i_tol_rad=math.radians(0.001), e_tol=4e-5, y_tol_m=1500.0, da_tol_m=6.0)
    assert phases.setup_done(0.0, 0.0, 0.0, 0.0, **tol)
    assert phases.setup_done(math.radians(0.002), 0.0, 0.0, 0.0, **tol) is None
    assert phases.setup_done(0.0, 5e-5, 0.0, 0.0, **tol) is None
    assert phases.setup_done(0.0, 0.0, 2000.0, 0.0, **tol) is None
    assert phases.setup_done(0.0, 0.0, 0.0, 7.0, **tol) is None
