"""tools.analysis.dense: the relative trajectory between 600 s truth samples.

Two references: an exact two-body case (both spacecraft on Keplerian orbits whose relative e- and
i-vectors are 88 deg apart, a Hill/Clohessy–Wiltshire ellipse whose radial–cross-track separation
has a sharp minimum between two samples), and one uninterrupted integration by the truth model of
the default scenario with a 900 s firing in the middle, sampled every 10 s.
"""
import math

import numpy as np
import pytest

from interfaces.astro.constants import MU_EARTH_M3_S2
from interfaces.astro.elements import keplerian_to_cartesian, mean_to_true
from tools.analysis import dense
from tools.analysis.logdata import Burn, LogData, Truth

S = 10**9
EP = 1_717_200_000 * S
A_M, I_RAD = 6_925_000.0, math.radians(97.5)
N_RAD_S = math.sqrt(MU_EARTH_M3_S2 / A_M**3)


def log_data(t_ns, yt, yc, burns=(), phases=()):
    def truth(y):
        return Truth(np.asarray(t_ns, dtype=np.int64), y[:, :3].copy(), y[:, 3:6].copy(),
                     y[:, 6].copy() if y.shape[1] > 6 else np.full(len(y), 4.0))
    return LogData({}, {}, EP, None, {"target": truth(yt), "chaser": truth(yc)}, list(phases), [], [],
                   list(burns), {}, 0, 0, 0, None)


def kepler(t_s, de=0.001, di_deg=0.02, angle_deg=88.0):
    """Target (e = 0.0005) and chaser two-body states at t_s: relative e-vector of size de at
    angle_deg from the relative i-vector (di along the inclination)."""
    t_s = np.asarray(t_s, float)
    e_t, w_t = 5e-4, 0.0
    ex_t, ey_t = e_t * math.cos(w_t), e_t * math.sin(w_t)
    # i-vector along +x (pure inclination difference): e-vector at angle_deg from it
    ex_c = ex_t + de * math.cos(math.radians(angle_deg))
    ey_c = ey_t + de * math.sin(math.radians(angle_deg))
    out = []
    for ex, ey, inc in ((ex_t, ey_t, I_RAD), (ex_c, ey_c, I_RAD + math.radians(di_deg))):
        e, w = math.hypot(ex, ey), math.atan2(ey, ex)
        m = N_RAD_S * t_s - w  # both start at argument of latitude 0 (same a: no drift)
        r, v = keplerian_to_cartesian(A_M, e, inc, 0.3, w, mean_to_true(m, e))
        out.append(np.hstack([r, v]))
    return out


def rw_exact(t_s):
    yt, yc = kepler(t_s)
    rho, _, _ = dense.rsw_state(yt[:, :3], yt[:, 3:], yc[:, :3], yc[:, 3:], dense.point_mass_accel)
    return rho, np.hypot(rho[:, 0], rho[:, 2])


def test_two_body_minimum_between_samples_is_found():
    # a 3-hour window; the 600 s sample grid placed (from the exact solution) where it misses the minima most
    fine = np.arange(0.0, 3 * 3600.0 + 1, 1.0)
    _, rw = rw_exact(fine)
    offset = max(range(0, 600, 10), key=lambda o: rw[o::600].min())
    t_s = fine[offset::600]
    yt, yc = kepler(t_s)
    data = log_data(EP + np.round(t_s * S).astype(np.int64), yt, yc)
    dr = dense.dense_relative(data, accel=dense.point_mass_accel)
    assert np.all(np.diff(dr.t_ns) == 10 * S)
    k = int(np.argmin(dr.rw_m))
    inside = (fine >= t_s[0]) & (fine <= t_s[-1])
    exact_min = rw[inside].min()
    # min of sqrt(R^2 + W^2) for a de = 6.92 km, a di = 2.42 km at 88 deg, from the mission-physics
    # note's linear formula sqrt(2) de di |cos phi| / sqrt(de^2 + di^2 + |de + di| |de - di|): 0.080 km
    # (the two-body orbits' second-order terms, a e^2 ~ 7 m, move it to 0.073 km)
    assert 60.0 < exact_min < 90.0
    assert dr.rw_m[k] == pytest.approx(exact_min, abs=0.05)       # on the 10 s grid: at most ~3 cm above
    near = np.abs(fine - (dr.t_ns[k] - EP) / S) <= 300       # the same pass (each orbit repeats it)
    assert abs((dr.t_ns[k] - EP) / S - fine[near][np.argmin(rw[near])]) <= 10
    # everywhere on the grid: within centimetres of the exact two-body relative position (measured
    # 0.0125 m over two days, at the one-sided stencils of the first and last interval)
    rho2, _ = rw_exact((dr.t_ns - EP) / S)
    assert np.abs(dr.r_m - rho2).max() < 0.03
    # the 600 s samples alone miss the minimum by far more
    sampled = np.hypot(*data.rel.r_m[:, [0, 2]].T).min()
    assert sampled - exact_min > 100.0


@pytest.fixture(scope="module")
def default_props():
    from interfaces.scenario import default_path, load

    sc = load(default_path())
    from tools.runtime.composition import build_sim

    sim = build_sim(sc)
    return sc, sim.prop, sim.isp_s


def test_a_firing_between_samples_matches_one_truth_integration(default_props):
    """Truth model of the default scenario, chaser 10 km behind with a 900 s +S firing from
    t = 1500 s: dense_relative from the 600 s samples vs the integration sampled every 10 s."""
    sc, props, isp = default_props
    e0 = EP
    t0 = 40 * 86400.0                                        # seconds since the epoch
    r, v = keplerian_to_cartesian(A_M, 1e-3, I_RAD, 0.3, 0.2, 0.0)
    rc, vc = keplerian_to_cartesian(A_M - 50.0, 2e-3, I_RAD + 3e-4, 0.3, 0.2, -10e3 / A_M)
    yc0 = np.concatenate([rc.reshape(3), vc.reshape(3), [4.0]])
    yt0 = np.concatenate([np.asarray(r).reshape(3), np.asarray(v).reshape(3), [4.0]])
    grid = t0 + np.arange(0, 4 * 3600 + 1, 10.0)
    burn_on, burn_off = t0 + 1500.0, t0 + 2400.0
    thrust = sc.data["chaser"]["thruster"]["thrust_n"]
    b = Burn(1, e0 + round(burn_on * S), e0 + round(burn_off * S), 0.0, 4.0, 0.0, "S", 1, thrust)
    _, yt = props["target"].propagate(t0, yt0, grid[-1], grid)
    _, yc = dense.propagate_chaser(props["chaser"], isp, t0, yc0, grid[-1], grid, [b], e0)
    k = np.flatnonzero(np.searchsorted(grid, burn_off) <= np.arange(len(grid)))[0]
    b = Burn(1, b.start_ns, b.stop_ns, 0.0, 4.0, float(yc[k, 6]), "S", 1, thrust)
    every = slice(None, None, 60)                            # the 600 s log
    t_ns = e0 + np.round(grid * S).astype(np.int64)
    data = log_data(t_ns[every], yt[every], yc[every], burns=[b])
    dr = dense.dense_relative(data)
    ref, _, _ = dense.rsw_state(yt[:, :3], yt[:, 3:6], yc[:, :3], yc[:, 3:6])
    assert np.array_equal(dr.t_ns, t_ns)
    err = np.linalg.norm(dr.r_m - ref, axis=1)
    # measured: 0.195 m (at the end, 55 km apart: the interpolation error grows with the separation;
    # 0.05 m without the firing); without the firing's CW response 4.0 m, without the frame's roll
    # term (point-mass frame rate) 3.2 m
    assert err.max() < 0.5, err.max()
    naive = dense.dense_relative(log_data(t_ns[every], yt[every], yc[every]))
    assert np.linalg.norm(naive.r_m - ref, axis=1).max() > 10 * err.max()
    no_roll = dense.dense_relative(data, accel=dense.point_mass_accel)
    assert np.linalg.norm(no_roll.r_m - ref, axis=1).max() > 5 * err.max()
