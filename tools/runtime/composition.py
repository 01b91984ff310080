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
    cfg = scenario.config
    props = {n: Propagator(cfg.force_model, cfg.integrator, cfg.epoch_ns, physical(cfg, n))
             for n in ("target", "chaser")}
    rngs = {n: rng_for(cfg.seed, f"gnss_{n}") for n in ("target", "chaser")}
    return TruthSimulator(cfg, cfg.epoch_ns, rngs, props)


def build_participant(name: str, scenario: Scenario):
    """Flight or ground, built from the typed, validated config (``interfaces.scenario_config``)."""
    cfg = scenario.config
    cls = participant_class(name)
    if name == "ground":
        return cls(cfg, cfg.epoch_ns, rng_for(cfg.seed, "ground"))
    return cls(cfg, rng_for(cfg.seed, "flight"))


def participant_class(name: str) -> type:
    """The component class of a participant (class attributes only: nothing is built)."""
    if name == "ground":
        from ground.component import GroundSegment

        return GroundSegment
    if name == "flight":
        from flight.controller import FlightController

        return FlightController
    raise ValueError(f"unknown participant {name!r}")


def consumed_topics() -> set[str]:
    """Every topic a component of the run takes as input (what a delta cycle is for)."""
    from interfaces.registry import topics_of
    from sim.truth import TruthSimulator

    classes = [TruthSimulator, *(participant_class(n) for n in PARTICIPANTS)]
    return {t for cls in classes for m in cls.inputs for t in topics_of(m)}
