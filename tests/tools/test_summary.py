"""tools.analysis.summary from hand-made log data: values follow from the inputs by construction.

The truth is two Keplerian orbits with a relative e-vector of 0.001 parallel to a 0.02 deg
inclination difference (the ideal ellipse 2a de x 4a de x 2a di = 13.85 x 27.7 x 4.83 km, and a
radial–cross-track separation that never drops below a di = 2.42 km).
"""
import math

import numpy as np
import pytest

from interfaces.astro.constants import MU_EARTH_M3_S2
from interfaces.astro.elements import keplerian_to_cartesian, mean_to_true
from tools.analysis import dense
from tools.analysis.logdata import Burn, LogData, Truth
from tools.analysis.summary import summarize

S = 1_000_000_000
DAY = 86400 * S
EP = 1_717_200_000 * S
A_M = 6_925_000.0


def truth(t_ns, ex, ey, inc):
    t_s = (t_ns - EP) / S
    e, w = math.hypot(ex, ey), math.atan2(ey, ex)
    n = math.sqrt(MU_EARTH_M3_S2 / A_M**3)
    r, v = keplerian_to_cartesian(A_M, e, inc, 0.3, w, mean_to_true(n * t_s - w, e))
    return Truth(t_ns, r, v, np.full(len(t_ns), 4.0))


def data(phases=True):
    t = EP + 32 * DAY + np.arange(0, 8 * 86400 + 1, 600, dtype=np.int64) * S
    i = math.radians(97.5)
    tr = {"target": truth(t, 5e-4, 0.0, i), "chaser": truth(t, 1.5e-3, 0.0, i + math.radians(0.02))}
    ch = [(EP + d * DAY, a, b, "x") for d, a, b in ((30, "commissioning", "raan"), (31, "raan", "approach"),
                                                      (32, "approach", "ellipse_setup"),
                                                      (33, "ellipse_setup", "circumnavigation"),
                                                      (35, "circumnavigation", "keeping"))] if phases else []

    def burn(bid, t0, dur_s, dv):
        return Burn(bid, t0, t0 + dur_s * S, dv, 4.0, 4.0, "S", 1, 0.0)

    burns = [burn(1, EP + 30 * DAY + 100 * S, 900, 1.35), burn(2, EP + 30 * DAY + 7000 * S, 300, 0.45),
             burn(3, EP + 32 * DAY + 100 * S, 600, 0.9), burn(4, EP + 36 * DAY, 60, 0.1)]
    tm = {"t_ns": np.array([EP + 30 * DAY, EP + 31 * DAY]), "soc": np.array([0.9, 0.62])}
    return LogData({}, {}, EP, EP + 40 * DAY, tr, ch, [], [], burns, tm, 1, 0, 1234, 12.5)


def test_summary_keys_and_values():
    d = data()
    # the firings' CW response must not enter a two-body case that has none: zero thrust
    s = summarize(d, dense.dense_relative(d, EP + 32 * DAY, None, accel=dense.point_mass_accel))
    assert s["ellipse_established"]
    assert s["rpo_days"] == pytest.approx(3.0)
    assert s["phase_end_days"] == pytest.approx({"commissioning": 30, "raan": 31, "approach": 32,
                                                 "ellipse_setup": 33, "circumnavigation": 35})
    assert s["total_dv_mps"] == pytest.approx(2.8)
    assert s["dv_by_phase_mps"] == pytest.approx({"raan": 1.8, "ellipse_setup": 0.9, "keeping": 0.1})
    assert s["rpo_dv_mps"] == pytest.approx(2.7)       # the RPO's firings: everything but keeping
    assert s["keeping_dv_mps"] == pytest.approx(0.1)
    assert s["max_burn_s"] == 900
    assert s["min_gap_between_burns_s"] == pytest.approx(7000 - 1000)
    assert s["min_soc"] == 0.62
    assert s["wall_s"] == 12.5 and s["messages"] == 1234 and s["tc_rejected"] == 1
    e = s["ellipse_km"]
    a_de, a_di = A_M * 1e-3 / 1e3, A_M * math.radians(0.02) / 1e3
    assert e["radial"] == pytest.approx(2 * a_de, rel=0.01)
    assert e["along_track"] == pytest.approx(4 * a_de, rel=0.01)
    assert e["cross_track"] == pytest.approx(2 * a_di, rel=0.01)
    expected_windows = {"after_approach": [32, 40], "circumnavigation": [33, 40], "first3d": [33, 36]}
    assert set(s["safety_windows"]) == set(expected_windows)
    for name, window in expected_windows.items():   # pytest.approx takes no nested containers
        assert s["safety_windows"][name] == pytest.approx(window), name
    # parallel e/i vectors: sqrt(R^2 + W^2) bottoms out at a di (W's amplitude, where R = 0)
    for key in ("min_rw_separation_km", "min_rw_separation_circumnavigation_km", "min_rw_separation_first3d_km"):
        assert s[key] == pytest.approx(a_di, rel=0.01), key
    assert 33 <= s["min_rw_separation_first3d_t_days"] <= 36
    # range never below the radial amplitude a de (R, S in quadrature: |rho| >= a de)
    assert s["min_range_km"] == pytest.approx(a_de, rel=0.02)
    assert s["min_rw_separation_sampled_km"] >= s["min_rw_separation_km"] - 1e-9


def test_no_phase_change_gives_every_key():
    s = summarize(data(phases=False))
    for k in ("ellipse_established", "rpo_days", "phase_end_days", "total_dv_mps", "dv_by_phase_mps", "ellipse_km",
              "max_burn_s", "min_gap_between_burns_s", "min_soc", "min_rw_separation_km", "min_range_km",
              "min_rw_separation_t_days", "wall_s", "messages"):
        assert k in s
    assert not s["ellipse_established"] and s["min_rw_separation_km"] is None
