"""Composition root (F Prime's topology): which components a run has and how they are built.

The one place that knows the concrete classes; the nodes and the transports only see the
Component protocol. Random generators: one per consumer, spawned from the run seed with a
fixed key per consumer, so adding a consumer never changes another's numbers.
"""
from __future__ import annotations

import numpy as np

from interfaces.scenario import Scenario

PARTICIPANTS = ("flight", "ground")
#: Fixed spawn keys: never renumber (it would change every seeded run).
RNG_KEYS = {"gnss_target": 0, "gnss_chaser": 1, "ground": 2, "flight": 3}
HEARTBEAT_NS = 6 * 3600 * 10**9


def rng_for(seed: int, consumer: str) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(RNG_KEYS[consumer],))))


def build_sim(scenario: Scenario):
    from sim.truth import TruthSimulator, physical

    from sim.dynamics.propagator import Propagator
    d = scenario.data
    props = {n: Propagator(d["force_model"], d["integrator"], scenario.epoch_ns, physical(d, n))
             for n in ("target", "chaser")}
    rngs = {n: rng_for(scenario.seed, f"gnss_{n}") for n in ("target", "chaser")}
    return TruthSimulator(d, scenario.epoch_ns, rngs, props)


def build_participant(name: str, scenario: Scenario):
    d = scenario.data
    if name == "ground":
        from ground.component import GroundSegment

        return GroundSegment(d, scenario.epoch_ns, rng_for(scenario.seed, "ground"))
    if name == "flight":
        from flight.controller import FlightController

        return FlightController(d, rng_for(scenario.seed, "flight"))
    raise ValueError(f"unknown participant {name!r}")
