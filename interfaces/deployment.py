"""The deployment: both spacecraft's osculating GCRF states at separation (the scenario epoch).

Shared by the truth simulator (its initial conditions) and the ground segment (the
launch provider's state vectors, what the ground knows before its first contact).
The target starts on the scenario's ``target.initial_elements``; the P-POD separation
changes the chaser's semi-major axis and eccentricity by ``chaser.separation`` (the
paper: +2.65 km and +0.00043), all other elements equal.
"""
from __future__ import annotations

import math

import numpy as np

from interfaces.astro.constants import MU_EARTH_M3_S2
from interfaces.astro.elements import keplerian_to_cartesian
from interfaces.scenario_config import MissionConfig

SPACECRAFT = ("target", "chaser")


def deployment_states(cfg: MissionConfig) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """{name: (r_gcrf_m, v_gcrf_m_s)} at the epoch, from the typed mission scenario."""
    el = cfg.target.initial_elements
    sep = cfg.chaser.separation
    out = {}
    for name, da_km, de in (("target", 0.0, 0.0), ("chaser", sep.delta_a_km, sep.delta_e)):
        r, v = keplerian_to_cartesian((el.a_km + da_km) * 1e3, el.e + de, math.radians(el.i_deg),
                                      math.radians(el.raan_deg), math.radians(el.argp_deg),
                                      math.radians(el.nu_deg), MU_EARTH_M3_S2)
        out[name] = (np.asarray(r, dtype=float), np.asarray(v, dtype=float))
    return out
