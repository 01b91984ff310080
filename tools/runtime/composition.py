"""Composition root (F Prime's topology): which components a run has and how they are built.

The one place that knows the concrete classes; the nodes and the transports only see the
Component protocol. Random generators: one per consumer, spawned from the run seed with a
fixed key per consumer, so adding a consumer never changes another's numbers.
"""
from __future__ import annotations

import numpy as np

from interfaces.scenario import Scenario
from interfaces.timeutil import NS_PER_S

PARTICIPANTS = ("flight", "ground")
#: Fixed spawn keys: never renumber (it would change every seeded run).
RNG_KEYS = {"gnss_target": 0, "gnss_chaser": 1, "ground": 2, "flight": 3, "dispersions": 4}
HEARTBEAT_NS = 6 * 3600 * 10**9


def rng_for(seed: int, consumer: str) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(RNG_KEYS[consumer],))))


def run_plan(scenario: Scenario):
    """The run's faults and drawn dispersions (issue 11; ``interfaces.faults``), or None when it has none."""
    from interfaces.faults import run_plan as plan_of

    ext = scenario.config.extensions
    if not (ext.get("faults") or ext.get("dispersions")):
        return None
    return plan_of(scenario.config, scenario.data, scenario.seed, rng_for(scenario.seed, "dispersions"),
                   scenario.path)


def build_sim(scenario: Scenario):
    """The truth simulator: both propagators share one environment context (Earth orientation
    from ``force_model.earth_orientation``, Sun/Moon tables: built once per run, extended as
    the run goes)."""
    from sim.truth import TruthSimulator, firing_physical, physical

    from sim.dynamics.propagator import Propagator
    from sim.environment.context import EnvironmentContext
    plan = run_plan(scenario)
    cfg = scenario.config if plan is None else plan.truth_config   # the truth flies the drawn values
    env = EnvironmentContext.from_force_model(cfg.epoch_ns, cfg.force_model)
    props = {n: Propagator(cfg.force_model, cfg.integrator, cfg.epoch_ns, physical(cfg, n), env=env)
             for n in ("target", "chaser")}
    firing = firing_physical(cfg, plan)
    if firing is not None:   # attitude_drag: the chaser's thrust-pointing areas while a firing executes
        props["chaser_firing"] = Propagator(cfg.force_model, cfg.integrator, cfg.epoch_ns, firing, env=env)
    rngs = {n: rng_for(cfg.seed, f"gnss_{n}") for n in ("target", "chaser")}
    return TruthSimulator(cfg, cfg.epoch_ns, rngs, props, plan=plan)


def uplink_key(scenario: Scenario) -> bytes:
    """The uplink key of the run, from the environment variable or key file the scenario's
    ``ground.uplink`` names (``interfaces.keys``): read here, handed to the components as bytes."""
    from interfaces.keys import load_uplink_key

    up = scenario.config.ground.uplink
    return load_uplink_key(env_var=up.key_env, key_file=up.key_file)


def build_participant(name: str, scenario: Scenario, key: bytes | None = None):
    """Flight or ground, built from the typed, validated config (``interfaces.scenario_config``),
    with its generator and the uplink key (default: :func:`uplink_key`)."""
    cfg = scenario.config
    cls = participant_class(name)
    key = uplink_key(scenario) if key is None else key
    if name == "ground":
        return cls(cfg, cfg.epoch_ns, rng_for(cfg.seed, "ground"), key=key, plan=run_plan(scenario))
    from flight.telecommand import UplinkVerifier

    up = cfg.ground.uplink
    max_age_s = up.max_age_s if up.max_age_s is not None else cfg.flight.stale_data_limit_min * 60.0
    verifier = UplinkVerifier(key, up.window, int(max_age_s * NS_PER_S), key_id=up.key_id)
    return cls(cfg, rng_for(cfg.seed, "flight"), verifier=verifier)


def participant_class(name: str) -> type:
    """The component class of a participant (class attributes only: nothing is built)."""
    if name == "ground":
        from ground.component import GroundSegment

        return GroundSegment
    if name == "flight":
        from flight.controller import FlightController

        return FlightController
    raise ValueError(f"unknown participant {name!r}")


def ports_of(name: str) -> type:
    """The ports of a component (``sim``, ``flight``, ``ground``): its name, inputs, input
    topics, outputs and wake-up types, from a module that imports no physics (the class
    inherits them: ``sim/ports.py``, ``flight/ports.py``, ``ground/ports.py``)."""
    if name == "sim":
        from sim.ports import TruthPorts

        return TruthPorts
    if name == "flight":
        from flight.ports import FlightPorts

        return FlightPorts
    if name == "ground":
        from ground.ports import GroundPorts

        return GroundPorts
    raise ValueError(f"unknown component {name!r}")


def consumed_topics() -> set[str]:
    """Every topic a component of the run takes as input (what a delta cycle is for)."""
    from interfaces.component import input_topics

    return {t for n in ("sim", *PARTICIPANTS) for t in input_topics(ports_of(n))}


def wake_topics() -> dict[str, frozenset[str] | None]:
    """Per participant, the input topics that call for its grant, or None: granted every step
    (``interfaces.component.wake_topics``; class attributes only, nothing is built)."""
    from interfaces.component import wake_topics as of

    return {n: of(ports_of(n)) for n in PARTICIPANTS}


def provisional_periods(scenario: Scenario) -> dict[str, int]:
    """Per participant that declares one (``poll_period_ns``), the period of the simulator's
    provisional grants to it (``tools.runtime.node.SimNode``): a guess of its next time, which
    changes how many round trips a run takes, never a message."""
    out = {}
    for n in PARTICIPANTS:
        period = getattr(participant_class(n), "poll_period_ns", None)
        if period is not None:
            out[n] = int(period(scenario.config))
    return out


def followed_answers() -> dict[str, tuple[str, ...]]:
    """Per participant granted every step (:func:`wake_topics` None: the one provisional
    grants are for), the others whose answers (time requests) it is sent over zenoh: each
    one that wakes only when due. A grant that names such a one may then start the
    participant's chain of provisional grants: it checks that one's answer itself
    (``tools.runtime.node.provisional_peer_holds``), so no round trip through the simulator
    waits for it. Ports only: nothing is imported beyond them."""
    wakes = wake_topics()
    return {n: tuple(q for q in PARTICIPANTS if q != n and wakes[q] is not None)
            for n in PARTICIPANTS if wakes[n] is None}


def inputs_of() -> dict[str, set[str]]:
    """Per participant, the topics it takes (``interfaces.component.input_topics``)."""
    from interfaces.component import input_topics

    return {n: set(input_topics(ports_of(n))) for n in PARTICIPANTS}


#: Per participant, the module that compiles its numba kernels ahead (``kernels_cached()``,
#: ``warm()``, runnable as ``python -m``); only the ground has one: the flight has no kernels,
#: and the truth's are the first called anyway.
KERNEL_WARMERS = {"ground": "ground.warm"}


def cold_kernels(name: str) -> bool:
    """True when participant ``name`` has numba kernels with no cache yet (the first run of a
    checkout), worth compiling before they are first called (:data:`KERNEL_WARMERS`)."""
    module = KERNEL_WARMERS.get(name)
    if module is None:
        return False
    import importlib

    return not importlib.import_module(module).kernels_cached()


def warm_kernels(name: str) -> None:
    """Compile participant ``name``'s numba kernels now (see :func:`cold_kernels`)."""
    import importlib

    importlib.import_module(KERNEL_WARMERS[name]).warm()
