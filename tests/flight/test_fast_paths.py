"""The flight software's fast paths give the same numbers, bit for bit, as the plain ones they
replace (issue 12): the guard's prediction of all nodes at once against one node at a time
(:func:`flight.guidance.keeping.relative_positions_m` and ``np.linalg.norm``), the relative
elements with the target's secular rates shared against the textbook ``along_track_rate`` /
finite-difference slope, and the lazily computed GNSS fix against ``argument_of_latitude``.
Random relative states (with a firing flown between the uplink and the prediction).
Per message (one GNSS fix and one illumination sample a minute): the fix gate's fast path
against the exact gate, the cached post-firing chaser against the firing-by-firing loop, the
one-state argument of latitude, the battery without a booked firing, the deadband bisection."""
import math

import numpy as np
import pytest

from flight.battery import Battery, BatteryParams
from flight.guidance.keeping import (GUARD_NODE_S, GUARD_U_STEPS, deadband_rad, guard_nodes,
                                     horizon_lower_bound_m, i_vector, min_range_at_nodes, min_range_lower_bound_m, predict_min_range,
                                     relative_positions_m, rw_min_separation_m)
from flight.onboard_state import Fix, OnboardState
from flight.orbit import MeanState, apply_burn, propagate, secular_rates
from flight.targets import along_track_rate, relative
from interfaces.astro.constants import MU_EARTH_M3_S2
from interfaces.astro.elements import (argument_of_latitude, argument_of_latitude_one, circular_elements_one,
                                       keplerian_to_cartesian)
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


# ---------------------------------------------------------------- per-message fast paths (issue 12)
def test_argument_of_latitude_of_one_state_is_the_u_of_circular_elements_one():
    rng = np.random.default_rng(11)
    for _ in range(2000):
        r = rng.normal(size=3) * rng.uniform(6.5e6, 8e6)
        v = rng.normal(size=3) * rng.uniform(6e3, 8e3)
        u = circular_elements_one(*map(float, r), *map(float, v), MU_EARTH_M3_S2)[5] % (2 * math.pi)
        assert argument_of_latitude_one(*map(float, r), *map(float, v)) == u
        assert argument_of_latitude(r, v) == u


def _reference_set_fix(nav: OnboardState, t_ns, r, v):
    """``OnboardState.set_fix`` as it was: numpy radius, the gate's every check, r_m at once."""
    if nav.fix is not None and t_ns <= nav.fix.t_ns:
        return None
    r, v = np.asarray(r, dtype=float), np.asarray(v, dtype=float)
    u = float(argument_of_latitude(r, v))
    why = nav.fix_gate(t_ns, r, v, u)
    if why is not None:
        nav.n_fixes_rejected += 1
        return why
    nav.fix = Fix(t_ns, r, v, u_rad=u, r_m=float(np.linalg.norm(r)))
    return None


@pytest.mark.parametrize("seed", range(6))
def test_the_fix_gate_fast_path_takes_and_rejects_what_the_exact_gate_does(seed):
    """Fixes spread over the gate's limits (radius, vis-viva a, along-track), some within a
    metre of a limit: the same verdicts, texts, counters and stored fix as the exact gate."""
    rng = np.random.default_rng(200 + seed)
    fast, ref = _nav(rng), OnboardState(700 * 60.0)
    ref.set_uplink({"target": {"epoch_ns": fast.target.t_ns, **_el(fast.target)},
                    "chaser": {"epoch_ns": fast.chaser.t_ns, **_el(fast.chaser), "n_fixes": 170}})
    ref.burns = list(fast.burns)
    assert ref.chaser == fast.chaser and ref.target == fast.target
    t_ns = 0
    for k in range(400):
        t_ns += (60 if k % 50 else 3 * 5740) * NS_PER_S      # (an outage now and then)
        c = ref.chaser_at(t_ns)
        e = math.hypot(c.ex, c.ey)
        r, v = keplerian_to_cartesian(c.a_m, e, I, rng.uniform(0, 6), rng.uniform(0, 6), rng.uniform(0, 6))
        r, v = np.reshape(r, 3), np.reshape(v, 3)
        kind = k % 4
        near = rng.choice([rng.uniform(-15e3, 15e3), rng.uniform(-2.0, 2.0), 0.0])   # from a limit (m)
        sign = rng.choice([-1.0, 1.0])
        if kind == 1:       # the radius at or near a limit, its vis-viva a the mean a (+- 10 km)
            rn = float(np.linalg.norm(r))
            new = c.a_m * (1 + rng.choice([-1, 1]) * e) + sign * (30e3 + near)
            r = r * (new / rn)
            a_osc = c.a_m + rng.uniform(-10e3, 10e3)
            v = v * math.sqrt(MU_EARTH_M3_S2 * (2.0 / new - 1.0 / a_osc)) / float(np.linalg.norm(v))
        elif kind == 2:     # the vis-viva a at or near a limit
            a_osc = c.a_m + sign * (30e3 + near)
            v = v * math.sqrt(MU_EARTH_M3_S2 * (2.0 / float(np.linalg.norm(r)) - 1.0 / a_osc)) / float(np.linalg.norm(v))
        elif kind == 3 and ref.fix is not None:     # along the orbit from the prediction
            along = np.cross(np.cross(r, v), r)
            r = r + rng.uniform(-60e3, 60e3) * along / np.linalg.norm(along)
        rl, vl = [float(x) for x in r], tuple(float(x) for x in v)
        assert fast.set_fix(t_ns, rl, vl) == _reference_set_fix(ref, t_ns, rl, vl)
        assert (fast.n_fixes_rejected, fast._along_rejects) == (ref.n_fixes_rejected, ref._along_rejects)
        if ref.fix is not None:
            assert (fast.fix.t_ns, fast.fix.u_rad, fast.fix.r_m) == (ref.fix.t_ns, ref.fix.u_rad, ref.fix.r_m)
    assert 0 < ref.n_fixes_rejected < 400


def _el(s: MeanState) -> dict:
    return {"a_m": s.a_m, "ex": s.ex, "ey": s.ey, "i_rad": s.i_rad, "raan_rad": s.raan_rad, "u_rad": s.u_rad}


def _plain_chaser_at(nav: OnboardState, t_ns: int) -> MeanState:
    s = nav.chaser
    for b in nav.burns:
        if b.stop_ns <= s.t_ns or b.start_ns >= t_ns:
            continue
        start, stop = max(b.start_ns, s.t_ns), min(b.stop_ns, t_ns)
        s = apply_burn(propagate(s, start), start, stop, b.accel_m_s2, b.axis)
    return propagate(s, t_ns)


@pytest.mark.parametrize("seed", range(10))
def test_the_cached_post_firing_chaser_is_the_firing_by_firing_one(seed):
    """Before, during, between and after firings (and after the firings change)."""
    rng = np.random.default_rng(300 + seed)
    nav = _nav(rng)
    b0 = nav.burns[0]
    nav.add_burn(b0.stop_ns + 3000 * NS_PER_S, b0.stop_ns + 3300 * NS_PER_S, "W", 1e-3)
    times = [0, b0.start_ns, b0.start_ns + 1, (b0.start_ns + b0.stop_ns) // 2, b0.stop_ns, b0.stop_ns + 3000 * NS_PER_S,
             b0.stop_ns + 3300 * NS_PER_S - 1, b0.stop_ns + 3300 * NS_PER_S, 2 * 86400 * NS_PER_S]
    for t_ns in times + [int(x) * NS_PER_S for x in rng.uniform(0, 86400, 30)]:
        assert nav.chaser_at(t_ns) == _plain_chaser_at(nav, t_ns)
        assert nav.relative_geometry_at([t_ns]) == [_geometry(nav.relative_at(t_ns))]
    nav.add_burn(4 * 86400 * NS_PER_S, 4 * 86400 * NS_PER_S + 600 * NS_PER_S, "S", -1e-3)
    for t_ns in (3 * 86400 * NS_PER_S, 4 * 86400 * NS_PER_S + 300 * NS_PER_S, 5 * 86400 * NS_PER_S):
        assert nav.chaser_at(t_ns) == _plain_chaser_at(nav, t_ns)


def _geometry(rel) -> tuple:
    ix, iy = i_vector(rel)
    return rel.a_m, rel.da_m, rel.dex, rel.dey, rel.along_track_m, ix, iy


def _plain_deadband_rad(a_de_m, a_di_m, min_sep_m):
    if rw_min_separation_m(a_de_m, a_di_m, 0.0) <= min_sep_m:
        return 0.0
    lo, hi = 0.0, 0.5 * math.pi
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if rw_min_separation_m(a_de_m, a_di_m, mid) >= min_sep_m:
            lo = mid
        else:
            hi = mid
    return lo


def test_the_written_out_deadband_bisection_is_the_plain_one():
    rng = np.random.default_rng(12)
    for _ in range(300):
        a_de, a_di = rng.uniform(0, 10e3, 2)
        m = rng.uniform(0, 4e3)
        assert deadband_rad(a_de, a_di, m) == _plain_deadband_rad(a_de, a_di, m)
    assert deadband_rad(0.0, 0.0, 0.0) == _plain_deadband_rad(0.0, 0.0, 0.0) == 0.0


class _PlainBattery(Battery):
    """The battery without its fast path: every sample through the piecewise general case."""

    def advance(self, t_ns: int) -> None:
        if t_ns > self.t_ns:
            self._advance_in_pieces(t_ns)


def test_the_battery_fast_path_integrates_as_the_piecewise_general_case():
    """Random sunlit samples and firings booked ahead (one, sometimes two, some starting
    within the next sample): the same energy, lowest SoC and bookings, bit for bit."""
    p = BatteryParams(45.0, 0.5, 0.3, 5.0, 14.0, 0.0, 20.0)
    rng = np.random.default_rng(13)
    fast, plain = Battery(p, 0), _PlainBattery(p, 0)
    t = 0
    for k in range(6000):
        if k % 20 == 0:
            start = t + int(rng.integers(1, 3000)) * NS_PER_S
            stop = start + int(rng.integers(60, 900)) * NS_PER_S
            for b in (fast, plain):
                b.add_firing(start, stop)
        t += int(rng.integers(1, 600)) * NS_PER_S
        f = float(rng.choice([0.0, 1.0, rng.uniform(-0.2, 1.2)]))
        fast.set_sunlit(t, f)
        plain.set_sunlit(t, f)
        assert (fast.energy_wh, fast.min_soc_seen, fast.t_ns, fast.firings) == \
            (plain.energy_wh, plain.min_soc_seen, plain.t_ns, plain.firings)
        assert fast.mean_sunlit() == plain.mean_sunlit()
    assert fast.soc == 1.0 or fast.min_soc_seen < 0.5      # (it did charge and discharge)


@pytest.mark.parametrize("seed", range(20))
def test_the_guard_lower_bound_is_below_the_grid_minimum(seed):
    """The bound that lets keeping skip the guard's grid (``a|de| - |(da, along)|``) never
    exceeds the grid's minimum range, whatever the e/i angle and the ellipse's offset."""
    rng = np.random.default_rng(400 + seed)
    nav = _nav(rng)
    for t_ns in (0, int(rng.uniform(1e4, 3e4)) * NS_PER_S):
        times, cols = guard_nodes(nav, t_ns, rng.uniform(0, 2 * 86400.0))
        exact, _ = min_range_at_nodes(times, cols)
        assert (exact, _) == predict_min_range(nav, t_ns, (len(times) - 1) * GUARD_NODE_S)
        for row in cols:
            assert min_range_lower_bound_m([row]) <= min_range_at_nodes([0], [row])[0]
        assert min_range_lower_bound_m(cols) <= exact


def _keeping_nav(rng) -> OnboardState:
    """A circumnavigation-like pair: the e/i ellipse of a few km, a small along-track offset and
    drift (Delta a up to 100 m), one firing flown."""
    nav = OnboardState(700 * 60.0)
    tgt = {"epoch_ns": 0, "a_m": A + rng.normal(0, 1e3), "ex": rng.normal(0, 1e-3), "ey": rng.normal(0, 1e-3),
           "i_rad": I + rng.normal(0, 0.01), "raan_rad": rng.uniform(0, 6), "u_rad": rng.uniform(0, 6)}
    ch = {**tgt, "a_m": tgt["a_m"] + rng.uniform(-100, 100), "ex": tgt["ex"] + rng.normal(0, 1e-3),
          "ey": tgt["ey"] + rng.normal(0, 1e-3), "i_rad": tgt["i_rad"] + rng.normal(0, 3e-4),
          "raan_rad": tgt["raan_rad"] + rng.normal(0, 3e-4), "u_rad": tgt["u_rad"] + rng.normal(0, 3e-4),
          "n_fixes": 170}
    nav.set_uplink({"target": tgt, "chaser": ch})
    nav.add_burn(600 * NS_PER_S, 900 * NS_PER_S, str(rng.choice(["R", "S", "W"])), float(rng.normal(0, 1e-4)))
    return nav


@pytest.mark.parametrize("seed", range(30))
def test_the_guard_horizon_bound_is_below_every_node_bound(seed):
    """The bound from the elements now (rates of the e-vectors and of the along-track offset)
    never exceeds the node-by-node bound of any node within the horizon (rounding aside)."""
    rng = np.random.default_rng(500 + seed)
    nav = _keeping_nav(rng)
    assert horizon_lower_bound_m(nav, 700 * NS_PER_S, 86400.0) == -math.inf     # during the firing
    finite = 0
    for t_ns in (900 * NS_PER_S, int(rng.uniform(1e3, 3e4)) * NS_PER_S):
        horizon_s = rng.uniform(0, 2 * 86400.0)
        bound = horizon_lower_bound_m(nav, t_ns, horizon_s)
        times, cols = guard_nodes(nav, t_ns, horizon_s)
        assert all(bound <= min_range_lower_bound_m([row]) + 1e-6 for row in cols)
        assert bound <= min_range_at_nodes(times, cols)[0]
        finite += math.isfinite(bound)
    assert finite == 2
