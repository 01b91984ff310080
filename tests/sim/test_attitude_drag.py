"""attitude_drag (issue 11): the chaser's drag area by attitude mode, the firing one only while a firing executes."""
import dataclasses

import numpy as np
import pytest

from interfaces.astro.constants import MU_EARTH_M3_S2
from interfaces.messages import ThrustCommandMsg
from interfaces.scenario import default_path, parse
from sim.dynamics.propagator import Propagator
from sim.truth import initial_states, physical
from tools.runtime import composition

SHORT_TEXT = (default_path().parent / "short_setup.yaml").read_text()
HOUR = 3600 * 10**9
FAULT = "faults: [{kind: attitude_drag, spacecraft: chaser, charging_drag_area_m2: 0.039, firing_drag_area_m2: 0.01}]"


def _sim(extra: str):
    sc = parse(SHORT_TEXT + "\n" + extra, "short+faults.yaml")
    return composition.build_sim(sc), sc


def test_the_firing_area_flies_exactly_over_the_executed_firing():
    sim, sc = _sim(FAULT)
    assert sim.prop["chaser"].physical.drag_area_m2 == 0.039          # charging (sun-pointing)
    assert sim.prop["chaser_firing"].physical.drag_area_m2 == 0.01    # thrust-pointing
    assert sim.prop["target"].physical.drag_area_m2 == 0.03
    assert sim.prop["chaser_firing"].physical.srp_area_m2 == sim.prop["chaser"].physical.srp_area_m2
    calls = []
    for key in ("chaser", "chaser_firing"):
        p = sim.prop[key]
        orig = p._setup   # every propagation (alone or with the other spacecraft's) starts there

        def rec(t0, y0, t1, ts=None, thrust=None, _k=key, _o=orig):
            calls.append((_k, t0, t1, thrust is not None))
            return _o(t0, y0, t1, ts, thrust)
        p._setup = rec
    e = sc.epoch_ns
    sim.update(e)
    start, stop = e + HOUR + 90 * 10**9, e + HOUR + 690 * 10**9
    sim.on_message(ThrustCommandMsg(e, 1, start, stop, "S", 1, 0.006, "u_cor"))
    sim.update(e + 3 * HOUR)
    firing = [(t0, t1) for k, t0, t1, thr in calls if k == "chaser_firing"]
    assert all(thr == (k == "chaser_firing") for k, _, _, thr in calls)
    assert firing == [((start - e) / 1e9, (stop - e) / 1e9)]                 # one segment: the firing
    segs = sorted((t0, t1) for _, t0, t1, _ in calls)                        # charging area before and after
    assert segs[0][0] == 0.0 and segs[-1][1] == 3 * 3600.0
    assert all(a[1] == b[0] for a, b in zip(segs, segs[1:]))                 # they tile the span


def test_equal_mode_areas_fly_the_plain_drag_area_bit_for_bit():
    """attitude_drag with both areas 0.045 is the drag_area fault 0.045: same numbers, firing or not."""
    a, sc = _sim("faults: [{kind: attitude_drag, spacecraft: chaser, charging_drag_area_m2: 0.045,"
                 " firing_drag_area_m2: 0.045}]")
    b, _ = _sim("faults: [{kind: drag_area, spacecraft: chaser, drag_area_m2: 0.045}]")
    e = sc.epoch_ns
    for s in (a, b):
        s.update(e)
        s.on_message(ThrustCommandMsg(e, 1, e + HOUR, e + HOUR + 600 * 10**9, "S", 1, 0.006, "u_cor"))
        s.update(e + 2 * HOUR)
    assert np.array_equal(a.y["chaser"], b.y["chaser"])


def test_drag_decay_of_a_is_proportional_to_the_area():
    """Over one orbit the drag loss of a (from the orbital energy, against a drag-free run) scales as Cd A / m
    (the drag acceleration is linear in A: M&G eq. 3.97) and is a decay."""
    sc = parse(SHORT_TEXT, "short.yaml")
    cfg = sc.config
    y0 = initial_states(cfg)["chaser"]
    base = physical(cfg, "chaser")
    period_s = 2 * np.pi * np.sqrt(np.linalg.norm(y0[:3]) ** 3 / MU_EARTH_M3_S2)

    def a_after(area):
        prop = Propagator(cfg.force_model, cfg.integrator, cfg.epoch_ns, dataclasses.replace(base, drag_area_m2=area))
        y1, _ = prop.propagate(0.0, y0, period_s)
        eps = 0.5 * np.dot(y1[3:6], y1[3:6]) - MU_EARTH_M3_S2 / np.linalg.norm(y1[:3])
        return -MU_EARTH_M3_S2 / (2 * eps)

    a0 = a_after(0.0)
    d_fire, d_charge = a_after(0.01) - a0, a_after(0.039) - a0
    assert d_fire < 0 and d_charge < 0
    assert d_charge / d_fire == pytest.approx(3.9, rel=1e-3)
