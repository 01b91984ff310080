"""Bench: the 7-day full-model validation case for one spacecraft, ours vs satkit (if installed).

Figures: wall time of our propagator (warm: JIT done, caches loaded; the cold start is shown
separately), force evaluations, steps, shadow boundaries located; with satkit importable, its
wall time on the same case in the same run (EGM96 20x20, NRLMSISE-00 with constant F10.7 150 /
Ap 15, SRP conical, Sun + Moon, no tides / relativity, RKV 9(8) at rel 1e-13), the ratio, and
the position difference after 7 days.
"""
from __future__ import annotations

import datetime as dt
import time
from pathlib import Path

import numpy as np

NAME = "propagate"
HELP = "7-day full-model propagation of one spacecraft, ours vs satkit (wall time, evaluations, difference)"

_CASE = Path(__file__).resolve().parents[2] / "scenarios" / "validation_full.yaml"


def _space_weather_csv() -> bytes:
    head = ("DATE,BSRN,ND,KP1,KP2,KP3,KP4,KP5,KP6,KP7,KP8,KP_SUM,AP1,AP2,AP3,AP4,AP5,AP6,AP7,AP8,"
            "AP_AVG,CP,C9,ISN,F10.7_OBS,F10.7_ADJ,F10.7_DATA_TYPE,F10.7_OBS_CENTER81,"
            "F10.7_OBS_LAST81,F10.7_ADJ_CENTER81,F10.7_ADJ_LAST81")
    rows = [head]
    d = dt.date(2024, 1, 1)
    while d <= dt.date(2024, 12, 31):
        rows.append(f"{d.isoformat()},2600,1," + ",".join(["30"] * 8) + ",240," + ",".join(["15"] * 8)
                    + ",15,0.8,4,100,150.0,150.0,OBS,150.0,150.0,150.0,150.0")
        d += dt.timedelta(days=1)
    return ("\n".join(rows) + "\n").encode()


def _satkit():
    from tools.bench.satkit_setup import offline_satkit

    return offline_satkit(_space_weather_csv())


def run(args) -> dict:
    from tools.cli.commands.propagate import load_case
    from sim.dynamics.propagator import Propagator

    epoch_ns, y0, phys, fm, integ, _ = load_case(str(_CASE))
    t_end = 7 * 86400.0
    w0 = time.perf_counter()
    warm = Propagator(fm, integ, epoch_ns, phys)
    warm.propagate(0.0, y0, 600.0)
    cold_s = time.perf_counter() - w0
    times = []
    for _ in range(3):
        prop = Propagator(fm, integ, epoch_ns, phys)
        w0 = time.perf_counter()
        y7, _ = prop.propagate(0.0, y0, t_end)
        times.append(time.perf_counter() - w0)
    ours_s = min(times)
    fig = {
        "ours_wall_s (best of 3)": round(ours_s, 3),
        "ours_first_call_incl_jit_or_cache_load_s": round(cold_s, 2),
        "ours_force_evaluations": prop.n_fev,
        "ours_steps": prop.n_steps,
        "ours_shadow_boundaries": prop.n_events,
        "integrator": f"DOP853 rtol {integ['rtol']:g} atol {integ['atol_m']:g} m",
    }
    sk = _satkit()
    if sk is None:
        fig["satkit"] = "not installed (pip install -e .[test])"
        return fig
    ps = sk.propsettings(abs_error=1e-8, rel_error=1e-13, gravity_degree=20, gravity_order=20,
                         gravity_model=sk.gravmodel.egm96, use_spaceweather=True,
                         use_sun_gravity=True, use_moon_gravity=True, tide_model=sk.tidemodel.none,
                         use_relativistic_correction=False, enable_interp=False)
    sp = sk.satproperties(cdaoverm=phys.cd * phys.drag_area_m2 / phys.mass_kg,
                          craoverm=phys.cr * phys.srp_area_m2 / phys.mass_kg)
    t0 = sk.time.from_unixtime(epoch_ns / 1e9)
    sk.propagate(y0[:6], t0, duration_secs=600.0, propsettings=ps, satproperties=sp)
    stimes = []
    for _ in range(3):
        w0 = time.perf_counter()
        res = sk.propagate(y0[:6], t0, duration_days=7.0, propsettings=ps, satproperties=sp)
        stimes.append(time.perf_counter() - w0)
    sk_s = min(stimes)
    fig["satkit_wall_s (best of 3)"] = round(sk_s, 3)
    fig["ratio_ours_over_satkit"] = round(ours_s / sk_s, 2)
    fig["position_difference_7d_m"] = round(float(np.linalg.norm(y7[:3] - np.asarray(res.pos))), 3)
    return fig
