"""tools.analysis.thrust_loss and `epg safety`: "the thruster never fires again" from each start.

Reference: a synthetic log from the default scenario's truth model (target and chaser 10 km apart,
a 900 s firing 1 h in; the chaser 200 m lower, so it passes the target within the horizon), and for a start before the firing one uninterrupted coasting integration of
both spacecraft from the logged truth at that start, sampled every 10 s.
"""
import math

import numpy as np
import pytest

from interfaces.astro.elements import keplerian_to_cartesian
from tools.analysis import dense, thrust_loss
from tools.analysis.logdata import Burn, LogData, Truth
from tools.cli import main

S = 10**9
EP = 1_717_200_000 * S
A_M, I_RAD = 6_925_000.0, math.radians(97.5)
T0_S = 40 * 86400.0
BURN_ON_S, BURN_OFF_S = T0_S + 3600.0, T0_S + 3600.0 + 900.0


@pytest.fixture(scope="module")
def run():
    from interfaces.scenario import default_path, load
    from tools.runtime.composition import build_sim

    sc = load(default_path())
    sim = build_sim(sc)
    props, isp = sim.prop, sim.isp_s
    r, v = keplerian_to_cartesian(A_M, 1e-3, I_RAD, 0.3, 0.2, 0.0)
    rc, vc = keplerian_to_cartesian(A_M - 200.0, 2e-3, I_RAD + 3e-4, 0.3, 0.2, -10e3 / A_M)
    yt0 = np.concatenate([np.reshape(r, 3), np.reshape(v, 3), [4.0]])
    yc0 = np.concatenate([np.reshape(rc, 3), np.reshape(vc, 3), [4.0]])
    grid = T0_S + np.arange(0, 86400 + 1, 600.0)
    thrust = sc.data["chaser"]["thruster"]["thrust_n"]
    b = Burn(1, EP + round(BURN_ON_S * S), EP + round(BURN_OFF_S * S), 0.0, 4.0, 4.0, "W", 1, thrust)
    _, yt = props["target"].propagate(T0_S, yt0, grid[-1], grid)
    _, yc = dense.propagate_chaser(props["chaser"], isp, T0_S, yc0, grid[-1], grid, [b], EP)
    t_ns = EP + np.round(grid * S).astype(np.int64)
    truth = {n: Truth(t_ns, y[:, :3].copy(), y[:, 3:6].copy(), y[:, 6].copy()) for n, y in (("target", yt), ("chaser", yc))}
    k = int(np.searchsorted(grid, BURN_OFF_S))
    b = Burn(1, b.start_ns, b.stop_ns, 0.0, 4.0, float(yc[k, 6]), "W", 1, thrust)
    t_setup_end = EP + round((T0_S + 12 * 3600) * S)
    phases = [(int(t_ns[0]), "approach", "ellipse_setup", "x"), (t_setup_end, "ellipse_setup", "circumnavigation", "x")]
    data = LogData({}, {}, EP, None, truth, phases, [], [], [b], {}, 0, 0, 0, None)
    return data, props


def test_start_times_every_orbit_through_the_setup_then_every_6_h(run):
    data, _ = run
    starts = np.array(thrust_loss.start_times(data))
    assert starts[0] == data.truth["target"].t_ns[0]
    setup_end = data.phase_changes[1][0]
    gaps_setup = np.diff(starts[starts <= setup_end]) / S
    period = 2 * math.pi * math.sqrt(A_M**3 / 3.986004415e14)
    assert np.all(gaps_setup <= period + 600) and np.all(gaps_setup[:-1] >= period - 1)  # on the 600 s grid
    assert setup_end in starts
    assert np.all(np.diff(starts[starts >= setup_end]) == 6 * 3600 * S)


def test_coasting_from_a_start_before_the_firing_matches_one_integration(run):
    data, props = run
    horizon_days = 0.4
    res = thrust_loss.analyse(data, horizon_days, props=props, jobs=1)
    first = res["starts"][0]
    assert first.branch_ns == data.burns[0].start_ns  # the log is the coasting truth until the firing
    s_s = (first.t_ns - EP) / S
    g = s_s + np.arange(0, horizon_days * 86400 + 1, 10.0)
    k = 0
    _, yt = props["target"].propagate(s_s, data.truth["target"].state(k), g[-1], g)
    _, yc = props["chaser"].propagate(s_s, data.truth["chaser"].state(k), g[-1], g)
    rho, _, _ = dense.rsw_state(yt[:, :3], yt[:, 3:6], yc[:, :3], yc[:, 3:6])
    ref_range = np.linalg.norm(rho, axis=1).min()
    ref_rw = np.hypot(rho[:, 0], rho[:, 2]).min()
    # measured: 1 mm and 5 mm (log interpolated until the firing, then a branch from the firing's start)
    assert first.min_range_m == pytest.approx(ref_range, abs=0.05)
    assert first.min_rw_m == pytest.approx(ref_rw, abs=0.05)
    # the firing (+W, 1.35 m/s) does matter: the logged (thrusting) trajectory's minimum differs (by 393 m)
    logged = dense.dense_relative(data, first.t_ns, first.t_ns + round(horizon_days * 86400 * S))
    assert abs(logged.rw_m.min() - ref_rw) > 50.0 or abs(logged.range_m.min() - ref_range) > 50.0
    # a start after the firing coasts along the log (until its end, then a propagated branch)
    later = [r for r in res["starts"] if r.t_ns > data.burns[0].stop_ns]
    assert later and all(r.branch_ns in (None, int(data.truth["target"].t_ns[-1])) for r in later)
    assert res["worst_min_range_km"] * 1e3 == pytest.approx(min(r.min_range_m for r in res["starts"]))


def test_two_processes_give_the_same_table(run):
    data, props = run
    a = thrust_loss.analyse(data, 0.3, props=props, jobs=1)
    b = thrust_loss.analyse(data, 0.3, props=props, jobs=2)
    assert [(r.min_range_m, r.min_rw_m) for r in a["starts"]] == [(r.min_range_m, r.min_rw_m) for r in b["starts"]]


def test_cli_rejects_bad_input(tmp_path):
    assert main(["safety", str(tmp_path / "missing.mcap")]) == 2
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file")
    assert main(["safety", str(bad)]) == 2
