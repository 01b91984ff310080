"""Maneuver blocks against an independent reference: two-body Cartesian flight with
constant RSW thrust (scipy DOP853), osculating elements from interfaces.astro.elements.

Without J2 the osculating elements are constant outside firings, so the change a block
produces is measured exactly; the blocks' sizing must deliver what they were asked for
(paper: i_cor changes i at the node, e_cor changes e without net Delta a, Omega_cor/u_cor
change a to the second).
"""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flight.blocks import e_cor, i_cor, raan_cor
from flight.blocks.common import along_track_step
from flight.orbit import MeanState, mean_motion, secular_rates
from flight.targets import Desired, relative
from interfaces.astro.constants import MU_EARTH_M3_S2 as MU
from interfaces.astro.elements import cartesian_to_keplerian, keplerian_to_cartesian

A = 6925.0e3
I = math.radians(35.0)
F = 0.006 / 4.0
N = mean_motion(A)
V = N * A


def _rhs(axis, acc):
    def f(t, y):
        r, v = y[:3], y[3:]
        rn = np.linalg.norm(r)
        a = -MU * r / rn ** 3
        if acc:
            R = r / rn
            W = np.cross(r, v)
            W /= np.linalg.norm(W)
            Sv = np.cross(W, R)
            a = a + acc * {"R": R, "S": Sv, "W": W}[axis]
        return np.concatenate([v, a])
    return f


def fly(y, duration_s, axis=None, acc=0.0):
    sol = solve_ivp(_rhs(axis, acc), (0, duration_s), y, method="DOP853", rtol=1e-12, atol=1e-6)
    return sol.y[:, -1]


def elements(y):
    k = cartesian_to_keplerian(y[:3], y[3:])
    return {"a": float(k["a_m"]), "ex": float(k["e"] * math.cos(k["argp_rad"])),
            "ey": float(k["e"] * math.sin(k["argp_rad"])), "i": float(k["i_rad"]), "raan": float(k["raan_rad"]),
            "u": float(k["u_rad"])}


def start_state(u_rad, e=1e-4):
    r, v = keplerian_to_cartesian(A, e, I, 0.0, 0.0, u_rad)
    return np.concatenate([np.asarray(r), np.asarray(v)])


def coast_to_u(y, u_target):
    u = elements(y)["u"]
    dt = ((u_target - u) % (2 * math.pi)) / N
    return fly(y, dt) if dt > 1 else y


def fire(y, intent, acc=F):
    y = coast_to_u(y, (intent.u_center_rad - 0.5 * N * intent.duration_s) % (2 * math.pi))
    return fly(y, intent.duration_s, intent.axis, intent.sign * acc)


def rel_for(di=0.0, draan=0.0, da=0.0, dex=0.0, dey=0.0):
    t = MeanState(0, A, 0.0, 0.0, I, 0.0, 0.0)
    c = MeanState(0, A + da, dex, dey, I + di, draan, 0.0)
    return relative(t, c)


DES = Desired(0.0, 0.0, math.radians(0.02), 0.0, 0.0, 0.0, False)


def test_i_cor_at_node_changes_inclination_by_the_analytic_amount():
    rel = rel_for(di=math.radians(0.015))       # 0.005 deg still to go
    it = i_cor.step(rel, DES, F, N, 900, 1)
    assert it.axis == "W" and it.sign == 1 and it.u_center_rad == pytest.approx(0.0, abs=1e-9)
    y0 = start_state(0.0)
    e0 = elements(coast_to_u(y0, 0.0))
    e1 = elements(fire(y0, it))
    assert math.degrees(e1["i"] - e0["i"]) == pytest.approx(0.005, rel=0.01)
    # at the node a cross-track firing leaves the node (almost) where it was
    draan = (e1["raan"] - e0["raan"] + math.pi) % (2 * math.pi) - math.pi
    assert abs(math.sin(I) * draan) < 0.01 * math.radians(0.005)


def test_i_cor_also_nulls_a_raan_residual_by_moving_the_firing_point():
    rel = rel_for(di=math.radians(0.017), draan=math.radians(0.002))
    need = i_cor.i_vector_error(rel, DES)
    it = i_cor.step(rel, DES, F, N, 900, 1)
    assert it.u_center_rad == pytest.approx(math.atan2(need[1], need[0]) % (2 * math.pi))
    y0 = start_state(0.0)
    e0 = elements(coast_to_u(y0, (it.u_center_rad - 0.5 * N * it.duration_s) % (2 * math.pi)))
    e1 = elements(fire(y0, it))
    draan = (e1["raan"] - e0["raan"] + math.pi) % (2 * math.pi) - math.pi
    got = (e1["i"] - e0["i"], math.sin(I) * draan)
    assert got[0] == pytest.approx(need[0], rel=0.02)
    assert got[1] == pytest.approx(need[1], rel=0.03)


def test_along_track_step_changes_a_to_the_second_and_pushes_e_where_asked():
    it = along_track_step("u_cor", 1000.0, 0.0, (0.0, 1e-4), F, N, 900, 1)
    assert it.axis == "S" and it.sign == 1
    y1 = fire(start_state(0.0), it)
    e0, e1 = elements(start_state(0.0)), elements(y1)
    assert e1["a"] - e0["a"] == pytest.approx(1000.0, abs=3.0)     # 1 s of thrust ~ 2.7 m
    dex, dey = e1["ex"] - e0["ex"], e1["ey"] - e0["ey"]
    assert math.degrees(math.atan2(dey, dex)) == pytest.approx(90.0, abs=1.0)
    x = 0.5 * N * it.duration_s
    assert math.hypot(dex, dey) == pytest.approx(2 * F * it.duration_s / V * math.sin(x) / x, rel=0.01)


def test_negative_along_track_firing_is_placed_half_an_orbit_away_for_the_same_e_change():
    it = along_track_step("raan_cor", -1000.0, 0.0, (1e-4, 0.0), F, N, 900, 1)
    assert it.sign == -1 and it.u_center_rad == pytest.approx(math.pi)
    y0 = start_state(0.0)
    e0, e1 = elements(y0), elements(fire(y0, it))
    assert e1["a"] - e0["a"] == pytest.approx(-1000.0, abs=3.0)
    assert e1["ex"] - e0["ex"] > 0 and abs(e1["ey"] - e0["ey"]) < 0.02 * (e1["ex"] - e0["ex"])


def test_e_cor_pair_changes_e_without_net_delta_a():
    need = (3e-4 * math.cos(0.7), 3e-4 * math.sin(0.7))
    first = e_cor.pair_first(need, -1, F, N, A, 900, 1)
    y0 = start_state(0.0)
    e0 = elements(y0)
    y1 = fire(y0, first)
    e_mid = elements(y1)
    second = along_track_step("e_cor", 0.0, e_mid["a"] - e0["a"],
                              (need[0] - (e_mid["ex"] - e0["ex"]), need[1] - (e_mid["ey"] - e0["ey"])), F, N, 900, 1)
    assert second.sign == 1
    y2 = fire(fly(y1, 5800.0), second)       # one orbit of charging first
    e2 = elements(y2)
    assert abs(e2["a"] - e0["a"]) < 3.0
    assert e2["ex"] - e0["ex"] == pytest.approx(need[0], rel=0.03)
    assert e2["ey"] - e0["ey"] == pytest.approx(need[1], rel=0.03)


def test_paper_e_cor_operation_changes_e_by_2f_te_over_v_with_no_net_delta_a():
    need = (2e-4, 0.0)
    ops = e_cor.paper_operation(need, 1, F, N, A, 900)
    main, q1, q3 = ops
    assert main.sign == 1 and q1.sign == q3.sign == -1
    assert q1.duration_s == q3.duration_s == main.duration_s // 2
    assert main.u_center_rad == pytest.approx(0.0) and q1.u_center_rad == pytest.approx(math.pi / 2)
    y = start_state(0.0)
    e0 = elements(y)
    for it in ops:
        y = fire(fly(y, 5800.0), it)
    e1 = elements(y)
    assert abs(e1["a"] - e0["a"]) < 3.0
    assert e1["ex"] - e0["ex"] == pytest.approx(2e-4, rel=0.02)
    assert abs(e1["ey"] - e0["ey"]) < 0.03 * 2e-4


def _raan_hold_case():
    """A chaser 2.65 km high and 11 000 km behind, the linear drift gain k = -3/2 n and 30 days to close."""
    rel = rel_for(da=2650.0)
    rel = type(rel)(**{**{k: getattr(rel, k) for k in rel.__slots__}, "along_track_m": -11_000e3})
    return rel, -1.5 * N, 30 * 86400.0


def test_raan_hold_level_closes_the_along_track_offset_in_the_linear_model():
    rel, k, T = _raan_hold_case()
    da_h = raan_cor.hold_level_m(rel, -25e3, T, k, 20e3)
    y_end = rel.along_track_m + (rel.drift_m_s + k * (da_h - rel.da_m)) * T
    assert y_end == pytest.approx(-25e3, abs=1.0)
    assert da_h < 0         # chaser behind: it must go lower to catch up


def test_j2_raan_rate_sensitivity_to_a_is_minus_seven_halves():
    # d(Omega_dot)/da = -7/2 Omega_dot / a (Vallado eq. 9-41 differentiated)
    r0 = secular_rates(A, 0, 0, I)[0]
    r1 = secular_rates(A + 100.0, 0, 0, I)[0]
    assert (r1 - r0) / 100.0 == pytest.approx(-3.5 * r0 / A, rel=1e-3)


def test_raan_hold_goes_deeper_only_when_its_firings_must_also_build_the_e_vector():
    rel, k, T = _raan_hold_case()
    shallow = raan_cor.hold_level_m(rel, -25e3, T, k, 20e3)
    h, t = raan_cor.plan_hold(rel, -25e3, T, k, 20e3, 0.0, lambda coast: (1e-5, 0.0), N)
    assert h == pytest.approx(shallow) and t == pytest.approx(T, rel=1e-6)
    need = 1.3e-3
    h, t = raan_cor.plan_hold(rel, -25e3, T, k, 20e3, 0.0, lambda coast: (need, 0.0), N)
    dv = 0.5 * N * (abs(h - rel.da_m) + abs(h))            # series down and back up (da = 2 dv / n)
    assert h < shallow and t < T
    assert 2 * dv / V * 0.96 >= need                      # its firings can build the e-vector change
    assert 2 * (dv - 0.5 * N * 25.0 * 2) / V * 0.96 < need  # and it is the shallowest (25 m steps) that can


def test_a_coasting_transfer_tops_up_its_hold_level_when_delta_a_falls_short():
    """RAAN series (top_up): an uplink shows Delta a short of the hold level during the coast (a
    firing delivered less than booked) -> the series resumes toward the hold level, sized by
    da = 2 f T / n; a shortfall inside the hysteresis, or a transfer without top_up, coasts on."""
    from flight.blocks.common import along_track_seconds_for_da
    from flight.blocks.u_cor import TOP_UP_FACTOR, AlongTrackTransfer, TransferState

    rel, k, T = _raan_hold_case()

    def at(da):
        r = rel_for(da=da)
        return type(r)(**{**{s: getattr(r, s) for s in r.__slots__}, "along_track_m": rel.along_track_m})

    args = (0.0, (0.0, 0.0), F, N, 900.0, 10.0, 10.0, 1.0, k)
    for top_up in (True, False):
        tr = AlongTrackTransfer("raan_cor", -25e3, T, 20e3, start_ns=0, top_up=top_up)
        it, _ = tr.step(rel, 0, *args)
        assert it is not None and it.sign == -1 and tr.state is TransferState.SERIES
        hold = tr.hold_da_m
        tr.state = TransferState.HOLD                 # the series was booked as done
        tol = 0.1 * abs(hold)
        short = 3.0 * tol                             # the uplink: 3 tolerances short of the hold level
        it, _ = tr.step(at(hold + short), 3600 * 10**9, *args)
        if not top_up:
            assert it is None and tr.state is TransferState.HOLD
            continue
        assert it is not None and it.sign == -1 and it.note.startswith("top-up") and tr.n_top_ups == 1
        assert it.duration_s == round(min(900.0, along_track_seconds_for_da(short, F, N)))
        tr.state = TransferState.HOLD
        it, _ = tr.step(at(hold + 0.9 * TOP_UP_FACTOR * tol), 7200 * 10**9, *args)
        assert it is None and tr.n_top_ups == 1       # inside the hysteresis: coast on
