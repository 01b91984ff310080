"""The flight software's fast paths give the same numbers, bit for bit, as the plain ones they
replace (issue 12): the guard's prediction of all nodes at once against one node at a time
(:func:`flight.guidance.keeping.relative_positions_m` and ``np.linalg.norm``), the relative
elements with the target's secular rates shared against the textbook ``along_track_rate`` /
finite-difference slope, and the lazily computed GNSS fix against ``argument_of_latitude``.
Random relative states (with a firing flown between the uplink and the prediction)."""
import math

import numpy as np
import pytest

from flight.guidance.keeping import GUARD_NODE_S, GUARD_U_STEPS, predict_min_range, relative_positions_m
from flight.onboard_state import OnboardState
from flight.orbit import MeanState, secular_rates
from flight.targets import along_track_rate, relative
from interfaces.astro.elements import argument_of_latitude, keplerian_to_cartesian
from interfaces.timeutil import NS_PER_S

A = 6922.5e3
I = math.radians(35.0)


def _nav(rng) -> OnboardState:
    nav = OnboardState(700 * 60.0)
    tgt = {"epoch_ns": 0, "a_m": A + rng.normal(0, 1e3), "ex": rng.normal(0, 1e-3), "ey": rng.normal(0, 1e-3),
           "i_rad": I + rng.normal(0, 0.01), "raan_rad": rng.uniform(0, 6), "u_rad": rng.uniform(0, 6)}
    ch = {"epoch_ns": 0, "a_m": tgt["a_m"] + rng.normal(0, 50), "ex": tgt["ex"] + rng.normal(0, 1e-3),
          "ey": tgt["ey"] + rng.normal(0, 1e-3), "i_rad": tgt["i_rad"] + rng.normal(0, 3e-4),
          "raan_rad": tgt["raan_rad"] + rng.normal(0, 3e-4), "u_rad": tgt["u_rad"] + rng.normal(0, 2e-3),
          "n_fixes": 170}
    nav.set_uplink({"target": tgt, "chaser": ch})
    start = int(rng.uniform(600, 7200)) * NS_PER_S
    nav.add_burn(start, start + 600 * NS_PER_S, str(rng.choice(["R", "S", "W"])), float(rng.normal(0, 1.5e-3)))
    return nav


def _one_node_at_a_time(nav, t_ns, horizon_s):
    u = np.linspace(0.0, 2.0 * math.pi, GUARD_U_STEPS, endpoint=False)
    best, best_t = math.inf, t_ns
    for k in range(int(horizon_s // GUARD_NODE_S) + 1):
        tk = t_ns + int(k * GUARD_NODE_S * NS_PER_S)
        d = float(np.min(np.linalg.norm(relative_positions_m(nav.relative_at(tk), u), axis=0)))
        if d < best:
            best, best_t = d, tk
    return best, best_t


@pytest.mark.parametrize("seed", range(20))
def test_guard_prediction_of_all_nodes_at_once_is_the_node_by_node_one(seed):
    rng = np.random.default_rng(seed)
    nav = _nav(rng)
    for t_ns, horizon_s in ((0, 2 * 86400.0), (int(rng.uniform(0, 3e4)) * NS_PER_S, rng.uniform(0, 3 * 86400.0))):
        assert predict_min_range(nav, t_ns, horizon_s) == _one_node_at_a_time(nav, t_ns, horizon_s)


@pytest.mark.parametrize("seed", range(20))
def test_relative_elements_share_the_target_rates_without_changing_a_bit(seed):
    rng = np.random.default_rng(100 + seed)
    tgt = MeanState(0, A + rng.normal(0, 1e4), rng.normal(0, 1e-3), rng.normal(0, 1e-3), I + rng.normal(0, 0.1),
                    rng.uniform(0, 6), rng.uniform(0, 6))
    ch = MeanState(0, tgt.a_m + rng.normal(0, 100), tgt.ex + rng.normal(0, 1e-3), tgt.ey, tgt.i_rad + 1e-4,
                   tgt.raan_rad + 1e-4, tgt.u_rad + 1e-3)
    rel = relative(tgt, ch)
    rate = along_track_rate(tgt, ch)
    up = MeanState(0, tgt.a_m + 1.0, tgt.ex, tgt.ey, tgt.i_rad, tgt.raan_rad, tgt.u_rad)
    lo = MeanState(0, tgt.a_m - 1.0, tgt.ex, tgt.ey, tgt.i_rad, tgt.raan_rad, tgt.u_rad)
    slope = (along_track_rate(tgt, up) - along_track_rate(tgt, lo)) / 2.0
    assert rel.drift_m_s == rate
    assert rel.da_drift_free_m == (ch.a_m - tgt.a_m) - rate / slope
    # and the slope is the analytic -3/2 n to first order (J2 corrections ~1e-3)
    n = secular_rates(tgt.a_m, 0.0, 0.0, tgt.i_rad)[2]
    assert slope == pytest.approx(-1.5 * n, rel=5e-3)


def test_a_lazy_fix_gives_the_argument_of_latitude_and_radius_of_its_state():
    rng = np.random.default_rng(7)
    nav = OnboardState(700 * 60.0)
    for k in range(1, 20):
        r, v = keplerian_to_cartesian(A, 1e-3, I, rng.uniform(0, 6), rng.uniform(0, 6), rng.uniform(0, 6))
        r, v = np.reshape(r, 3), np.reshape(v, 3)
        nav.set_fix(k * 60 * NS_PER_S, tuple(float(x) for x in r), list(v))
        assert nav.fix.u_rad == float(argument_of_latitude(r, v))
        assert nav.fix.r_m == float(np.linalg.norm(r))
    nav.set_fix(60 * NS_PER_S, (1.0, 0.0, 0.0), (0.0, 1.0, 0.0))   # older than the newest: ignored
    assert nav.fix.t_ns == 19 * 60 * NS_PER_S
