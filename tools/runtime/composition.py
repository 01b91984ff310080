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
RNG_KEYS = {"gnss_target": 0, "gnss_chaser": 1, "ground": 2, "flight": 3, "dispersions": 4}
HEARTBEAT_NS = 6 * 3600 * 10**9


def rng_for(seed: int, consumer: str) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(RNG_KEYS[consumer],))))


def run_plan(scenario: Scenario):
    """The run's faults and drawn dispersions (issue 11; ``interfaces.faults``), or None when it has none."""
    from interfaces.faults import run_plan as plan_of

    if not (scenario.data.get("faults") or scenario.data.get("dispersions")):
        return None
    return plan_of(scenario.data, scenario.seed, rng_for(scenario.seed, "dispersions"), scenario.path)


def build_sim(scenario: Scenario):
    from sim.truth import TruthSimulator, physical

    from sim.dynamics.propagator import Propagator
    plan = run_plan(scenario)
    d = scenario.data if plan is None else plan.truth_data   # the truth flies the drawn values
    props = {n: Propagator(d["force_model"], d["integrator"], scenario.epoch_ns, physical(d, n))
             for n in ("target", "chaser")}
    rngs = {n: rng_for(scenario.seed, f"gnss_{n}") for n in ("target", "chaser")}
    return TruthSimulator(d, scenario.epoch_ns, rngs, props, plan=plan)


def build_participant(name: str, scenario: Scenario):
    d = scenario.data
    cls = participant_class(name)
    if name == "ground":
        return cls(d, scenario.epoch_ns, rng_for(scenario.seed, "ground"), plan=run_plan(scenario))
    return cls(d, rng_for(scenario.seed, "flight"))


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
