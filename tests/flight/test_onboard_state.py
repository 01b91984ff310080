"""Onboard state: J2 propagation of uplinked mean elements, firings added, staleness, GNSS timing."""
import math

import numpy as np
import pytest

from flight.onboard_state import OnboardState
from flight.orbit import mean_motion, secular_rates
from interfaces.astro.elements import keplerian_to_cartesian

S = 1_000_000_000
A = 6922.5e3
I = math.radians(35.008)


def el(t_s, a=A, u=0.0, n_fixes=170):
    return {"epoch_t_s": t_s, "a_m": a, "ex": 8e-4, "ey": 0.0, "i_rad": I, "raan_rad": 0.1, "u_rad": u,
            "sigma": {"a_m": 1.0, "ex": 1e-6, "ey": 1e-6, "i_rad": 1e-6, "raan_rad": 1e-6, "u_rad": 1e-6},
            "n_fixes": n_fixes}


def test_propagation_uses_the_j2_secular_rates():
    nav = OnboardState(700 * 60.0)
    nav.set_uplink({"target": el(0.0), "chaser": el(0.0)})
    t = 86400 * S
    s = nav.target_at(t)
    raan_dot, argp_dot, u_dot = secular_rates(A, 8e-4, 0.0, I)
    # paper orbit: RAAN regresses about 6.1 deg/day, perigee advances about 8.8 deg/day
    assert math.degrees(raan_dot) * 86400 == pytest.approx(-6.12, abs=0.02)
    assert math.degrees(argp_dot) * 86400 == pytest.approx(8.80, abs=0.02)
    assert s.raan_rad == pytest.approx((0.1 + raan_dot * 86400) % (2 * math.pi))
    assert math.atan2(s.ey, s.ex) == pytest.approx(math.remainder(argp_dot * 86400, 2 * math.pi))


def test_an_executed_firing_changes_the_onboard_chaser_a_by_2ft_over_n():
    nav = OnboardState(700 * 60.0)
    nav.set_uplink({"target": el(0.0), "chaser": el(0.0)})
    nav.add_burn(1000 * S, 1900 * S, "S", 0.0015)
    rel = nav.relative_at(3000 * S)
    assert rel.da_m == pytest.approx(2 * 0.0015 * 900 / mean_motion(A), rel=0.01)


def test_chaser_estimate_from_an_arc_with_a_firing_is_not_used():
    nav = OnboardState(700 * 60.0)
    nav.set_uplink({"target": el(0.0), "chaser": el(0.0)})
    nav.add_burn(1000 * S, 1900 * S, "S", 0.0015)
    expected = nav.chaser_at(10000 * S).a_m
    nav.set_uplink({"target": el(10000.0), "chaser": el(10000.0, a=A + 1234.0, n_fixes=160)})
    assert nav.last_update_skipped and nav.n_chaser_skipped == 1
    assert nav.chaser_at(10000 * S).a_m == pytest.approx(expected)
    assert nav.target.t_ns == 10000 * S       # the target estimate is always taken
    # an arc after the firing is clean: taken
    nav.set_uplink({"target": el(20000.0), "chaser": el(20000.0, a=A + 2400.0, n_fixes=60)})
    assert not nav.last_update_skipped and nav.chaser_at(20000 * S).a_m == pytest.approx(A + 2400.0)


def test_staleness_limit():
    nav = OnboardState(600.0)
    assert nav.stale(0)                      # nothing received yet
    nav.set_uplink({"target": el(0.0), "chaser": el(0.0)})
    assert not nav.stale(600 * S)
    assert nav.stale(601 * S)


def test_time_at_argument_of_latitude_from_gnss():
    nav = OnboardState(7000.0)
    nav.set_uplink({"target": el(0.0), "chaser": el(0.0)})
    r, v = keplerian_to_cartesian(A, 0.0, I, 0.1, 0.0, 0.3)
    nav.set_fix(0, np.asarray(r), np.asarray(v))
    rate = secular_rates(A, 8e-4, 0.0, I)[2]
    t = nav.time_at_u(0.3 + 1.0, 0)
    assert t / S == pytest.approx(1.0 / rate, abs=1.0)
    assert t % S == 0
    later = nav.time_at_u(0.3 + 1.0, t + S)
    assert (later - t) / S == pytest.approx(2 * math.pi / rate, abs=1.0)


def test_relative_state_is_averaged_between_firings_and_common_mode_cancels():
    nav = OnboardState(7000 * 60.0)
    nav.set_uplink({"target": el(0.0), "chaser": el(0.0, a=A + 10.0)})
    # second clean contact: the measured Delta a is 20 m -> running mean of two: 15 m
    nav.set_uplink({"target": el(10000.0), "chaser": el(10000.0, a=A + 20.0)})
    assert nav.relative_at(10000 * S).da_m == pytest.approx(15.0)
    # a common-mode jump of both estimates (mean-theory error) leaves Delta a alone
    nav.set_uplink({"target": el(20000.0, a=A + 300.0), "chaser": el(20000.0, a=A + 315.0)})
    assert nav.relative_at(20000 * S).da_m == pytest.approx(15.0)


# ---------------------------------------------------------------- onboard GNSS fix gate
def _orbit_fixes(t_s, seed=0):
    """Fixes of the orbit whose mean elements are ``el(0)`` (Eckstein-Hechler J2-J6 short
    periodic terms included, ground.mean_elements), 5 m / 5 cm/s noise: what a real
    receiver gives, osculating, around the onboard mean orbit."""
    from ground import mean_elements as me
    m = me.propagate_mean(me.MeanElements(A, 8e-4, 0.0, I, 0.1, 0.0), np.asarray(t_s, float))
    r, v = me.mean_to_osculating(m)
    rng = np.random.default_rng(seed)
    return r + rng.normal(0.0, 5.0, r.shape), v + rng.normal(0.0, 0.05, v.shape)


def test_fix_gate_takes_every_real_fix_over_two_orbits():
    """J2's short-periodic terms (~10 km in a) stay inside the gate: nothing is rejected."""
    nav = OnboardState(7000.0 * 60)
    nav.set_uplink({"target": el(0.0), "chaser": el(0.0)})
    t = np.arange(0.0, 2 * 5740.0, 60.0)
    r, v = _orbit_fixes(t)
    assert all(nav.set_fix(int(tk * S), rk, vk) is None for tk, rk, vk in zip(t, r, v))
    assert nav.n_fixes_rejected == 0 and nav.fix.t_ns == int(t[-1] * S)


def test_fix_gate_rejects_impossible_fixes_and_keeps_the_last_good_one():
    nav = OnboardState(7000.0 * 60)
    nav.set_uplink({"target": el(0.0), "chaser": el(0.0)})
    t = np.arange(0.0, 1200.0, 60.0)
    r, v = _orbit_fixes(t, 1)
    for k in range(10):
        assert nav.set_fix(int(t[k] * S), r[k], v[k]) is None
    good = nav.fix
    rhat = r[10] / np.linalg.norm(r[10])
    along = np.cross(np.cross(r[10], v[10]), r[10])
    along /= np.linalg.norm(along)
    bad = [(r[10] + 100e3 * rhat, v[10]),                 # 100 km high: radius and a impossible
           (r[11], v[11] * 1.02),                          # 150 m/s too fast: a off by ~270 km
           (r[12] + 100e3 * along, v[12])]                 # 100 km ahead along the orbit
    for k, (rk, vk) in enumerate(bad):
        assert nav.set_fix(int(t[10 + k] * S), rk, vk) is not None
    assert nav.fix == good and nav.n_fixes_rejected == 3
    assert nav.set_fix(int(t[13] * S), r[13], v[13]) is None      # good fixes are taken again


def test_fix_gate_resumes_after_an_outage_and_reseeds_after_a_bad_reference():
    nav = OnboardState(7000.0 * 60)
    nav.set_uplink({"target": el(0.0), "chaser": el(0.0)})
    t = np.concatenate([[0.0], 3 * 5740.0 + np.arange(0.0, 600.0, 60.0)])
    r, v = _orbit_fixes(t, 2)
    assert nav.set_fix(0, r[0], v[0]) is None
    assert nav.set_fix(int(t[1] * S), r[1], v[1]) is None    # 3 orbits later: absolute checks only
    # a reference 100 km off along the orbit (passes the absolute checks) is taken once...
    nav2 = OnboardState(7000.0 * 60)
    nav2.set_uplink({"target": el(0.0), "chaser": el(0.0)})
    along = np.cross(np.cross(r[1], v[1]), r[1])
    assert nav2.set_fix(int(t[1] * S), r[1] + 100e3 * along / np.linalg.norm(along), v[1]) is None
    # ...then the good fixes disagree with it: 3 rejected, the 4th re-seeds the reference
    verdicts = [nav2.set_fix(int(tk * S), rk, vk) for tk, rk, vk in zip(t[2:], r[2:], v[2:])]
    assert [w is not None for w in verdicts[:4]] == [True, True, True, False]
    assert all(w is None for w in verdicts[4:])


def test_fix_gate_before_the_first_uplink():
    nav = OnboardState(7000.0 * 60)
    r, v = keplerian_to_cartesian(A, 8e-4, I, 0.1, 0.0, 0.3)
    assert nav.set_fix(0, np.asarray(r), np.asarray(v)) is None
    assert nav.set_fix(60 * S, 2 * np.asarray(r), np.asarray(v)) is not None     # not a LEO radius
    assert nav.set_fix(120 * S, np.asarray(r), 1.2 * np.asarray(v)) is not None  # 1.5 km/s too fast
