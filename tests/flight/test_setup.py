"""Ellipse-setup guidance: an e_cor round interrupted half-way is planned again from fresh data."""
import dataclasses
import math

import pytest

from flight.blocks import u_cor
from flight.guidance.base import GuidanceContext
from flight.guidance.config import GuidanceConfig
from flight.guidance.setup import EllipseSetupGuidance, SetupStep
from flight.onboard_state import OnboardState
from flight.targets import Desired

S = 1_000_000_000
A = 6922.5e3
I = math.radians(35.008)


def _nav(t_ns, dex, da=0.0):
    """Chaser on the V-bar with the desired i-vector (0.02 deg) and an e-vector to build."""
    nav = OnboardState(700 * 60.0)
    tgt = {"epoch_ns": t_ns, "a_m": A, "ex": 8e-4, "ey": 0.0, "i_rad": I, "raan_rad": 0.05, "u_rad": 1.0}
    ch = dict(tgt, a_m=A + da, ex=8e-4 + dex, i_rad=I + math.radians(0.02), n_fixes=170)
    nav.set_uplink({"target": tgt, "chaser": ch})
    return nav


def _guidance(nav, t_ns):
    desired = Desired(0.0, 0.001, math.radians(0.02), 0.0, 0.0, 0.0, True)
    ctx = GuidanceContext(nav, desired, GuidanceConfig(), 900.0, 1.0, 50e3, lambda: 0.006 / 4.0)
    return EllipseSetupGuidance(ctx, t_ns)


def test_a_half_flown_pair_is_dropped_and_the_next_round_sized_from_fresh_data():
    t = 10**18
    g = _guidance(_nav(t, 0.0), t)
    first = g.intent(g.ctx.nav.relative_at(t), t)
    assert g.step is SetupStep.E_COR and first.block == "e_cor" and "series to hold" in first.note
    tr = g.transfer
    tr.state = u_cor.TransferState.HOLD             # the first half flew; the reversed one waits
    g.on_interrupted(t + 3600 * S)
    (ev,) = g.drain_events()
    assert ev.event_id == "e_cor_replanned" and "hold" in ev.text
    assert g.transfer is None and g.idle
    # fresh data after the outage: half of the e-vector change is done, the rest is planned anew
    t2 = t + 12 * 3600 * S
    g.ctx = dataclasses.replace(g.ctx, nav=_nav(t2, 0.5e-3))
    again = g.intent(g.ctx.nav.relative_at(t2), t2)
    assert g.transfer is not tr and "series to hold" in again.note
    assert again.duration_s < first.duration_s       # half the e-vector error left: a shorter first firing


@pytest.mark.parametrize("state", [u_cor.TransferState.START, u_cor.TransferState.DONE])
def test_nothing_to_drop_before_a_round_starts_or_after_it_ends(state):
    t = 10**18
    g = _guidance(_nav(t, 0.0), t)
    g.intent(g.ctx.nav.relative_at(t), t)
    g.transfer.state = state
    tr = g.transfer
    g.on_interrupted(t)
    assert g.transfer is tr and not g.drain_events()


def test_the_paper_operations_left_in_the_queue_are_dropped():
    from flight.guidance.config import ECorMode

    t = 10**18
    g = _guidance(_nav(t, 0.0), t)
    g.ctx = dataclasses.replace(g.ctx, cfg=dataclasses.replace(g.ctx.cfg, e_cor_mode=ECorMode.PAPER))
    main = g.intent(g.ctx.nav.relative_at(t), t)
    assert main.note == "op1 main" or main.note == "op2 main"
    assert len(g.queue) == 2
    g.on_interrupted(t)
    assert g.queue == [] and [e.event_id for e in g.drain_events()] == ["e_cor_replanned"]


def _ellipse_but_centre(g, t_ns, y_m):
    """Onboard elements at ``t_ns`` with the i-vector, the e-vector (as the setup aims it) and
    Delta a on target, the centre ``y_m`` along-track: g's context reads them."""
    from flight.blocks import i_cor

    def nav_for(dex, dey, da):
        nav = OnboardState(700 * 60.0)
        tgt = {"epoch_ns": t_ns, "a_m": A, "ex": 8e-4, "ey": 0.0, "i_rad": I, "raan_rad": 0.05, "u_rad": 1.0}
        ch = dict(tgt, a_m=A + da, ex=8e-4 + dex, ey=dey, i_rad=I + math.radians(0.02), u_rad=1.0 + y_m / A,
                  n_fixes=170)
        nav.set_uplink({"target": tgt, "chaser": ch})
        return nav

    g.ctx = dataclasses.replace(g.ctx, nav=nav_for(0.0, 0.0, 0.0))
    rel = g.ctx.nav.relative_at(t_ns)
    ex, ey = g.ctx.e_need(rel, t_ns, g.e_ref_ns)
    g.ctx = dataclasses.replace(g.ctx, nav=nav_for(ex, ey, g.ctx.da_star(rel)))
    rel = g.ctx.nav.relative_at(t_ns)
    assert math.hypot(*g.ctx.e_need(rel, t_ns, g.e_ref_ns)) < 1e-9
    assert math.hypot(*i_cor.i_vector_error(rel, g.ctx.desired, True)) < 1e-9
    assert abs(rel.da_m - g.ctx.da_star(rel)) < 0.05 and rel.along_track_m == pytest.approx(y_m, abs=1.0)
    return rel


def test_a_long_setup_hands_the_centre_over_to_keeping_once_e_and_i_hold():
    """A centre 3 km off (differential drag undoing every Delta a trim: campaign run 22 stayed
    in the setup for 20 days) ends the setup after setup_handover_days, not before, and only
    when keeping follows; with the centre in tolerance the setup ends as it always did."""
    t0 = 0
    g = EllipseSetupGuidance(_guidance(_nav(t0, 0.0), t0).ctx, t0, centre_to_keeping=True)
    days = g.ctx.cfg.setup_handover_days
    assert days == 5.0
    early = t0 + int((days - 0.1) * 86400) * S
    late = t0 + int((days + 0.1) * 86400) * S
    assert g.done(_ellipse_but_centre(g, early, 3000.0), early) is None
    why = g.done(_ellipse_but_centre(g, late, 3000.0), late)
    assert why and why.startswith("ellipse established, centre left to keeping") and "+3.00 km" in why
    assert g.done(_ellipse_but_centre(g, early, 500.0), early).startswith("ellipse established:")
    # no keeping to follow, or the handover switched off: the setup goes on
    alone = EllipseSetupGuidance(g.ctx, t0, centre_to_keeping=False)
    assert alone.done(_ellipse_but_centre(alone, late, 3000.0), late) is None
    off = EllipseSetupGuidance(dataclasses.replace(g.ctx, cfg=dataclasses.replace(g.ctx.cfg, setup_handover_days=0.0)),
                               t0, centre_to_keeping=True)
    assert off.done(_ellipse_but_centre(off, late, 3000.0), late) is None
