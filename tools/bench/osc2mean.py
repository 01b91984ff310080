"""Benchmark: batch osculating -> mean conversion (Eckstein-Hechler), ours vs brahe."""
from __future__ import annotations

import time

import numpy as np

NAME = "osc2mean"
HELP = "osculating -> mean elements for 100,000 states (Eckstein-Hechler; brahe Brouwer-Lyddane if installed)"
N_STATES = 100_000


def _states(n: int):
    from ground import mean_elements as me
    rng = np.random.default_rng(2026)
    mean = me.MeanElements(rng.uniform(6.85e6, 7.0e6, n), rng.normal(0, 1e-3, n), rng.normal(0, 1e-3, n),
                           np.radians(rng.uniform(30.0, 40.0, n)), rng.uniform(0, 2 * np.pi, n),
                           rng.uniform(0, 2 * np.pi, n))
    return me.mean_to_osculating(mean)


def _best_of(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def run(args=None) -> dict:
    from ground import mean_elements as me
    r, v = _states(N_STATES)
    me.osculating_to_mean(r[:10], v[:10])          # compile / load the numba cache
    _, iters = me.osculating_to_mean(r, v, return_iterations=True)
    dt = _best_of(lambda: me.osculating_to_mean(r, v), 5)
    figures = {
        "theory": me.THEORY_NAME,
        "states": N_STATES,
        "ours_conversions_per_s": round(N_STATES / dt),
        "ours_seconds": round(dt, 4),
        "ours_mean_iterations": round(float(iters.mean()), 2),
    }
    try:
        import brahe
    except ImportError:
        figures["brahe"] = "not installed"
        return figures
    from interfaces.astro import elements as el
    k = el.cartesian_to_keplerian(r, v, brahe.GM_EARTH)
    koe = np.stack([k["a_m"], k["e"], k["i_rad"], k["raan_rad"], k["argp_rad"], k["M_rad"]], axis=-1)
    e0 = brahe.Epoch.from_gps_seconds(0.0)
    epochs = [e0] * N_STATES
    method = brahe.MeanElementMethod.BROUWER_LYDDANE
    fmt = brahe.AngleFormat.RADIANS
    dtb = _best_of(lambda: brahe.states_koe_osc_to_mean(epochs, koe, method, fmt), 3)
    figures["brahe_brouwer_lyddane_conversions_per_s"] = round(N_STATES / dtb)
    figures["brahe_seconds"] = round(dtb, 4)
    figures["brahe_note"] = "first-order Brouwer-Lyddane, Keplerian input (our Cartesian->elements step not included)"
    return figures
