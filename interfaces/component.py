"""The shape every flight, ground and sim component has (Basilisk module / F Prime component).

A component is a plain Python object. It never imports a transport, reads the wall clock
or draws from a global random generator. The node runner (``tools/runtime/node.py``) delivers its
inputs in a deterministic order and calls it at the simulated times it asked for:

1. ``reset(t_ns)`` once, at the scenario epoch;
2. at every grant ``t_ns`` that names it (all of them, unless it wakes only when due, below):
   ``on_message(msg)`` for each new input (sorted by
   ``(msg.t_ns, topic, seq)``), then ``update(t_ns)`` which returns the messages to
   publish now (each stamped ``t_ns``, or earlier for buffered data, never later);
3. ``next_wakeup_ns()``: the next simulated time it must act, or ``None``.

Messages a component publishes at grant ``t`` reach other participants at the next
grant, which the time master issues at the same ``t`` when anything was sent (a delta
cycle), so a reply never waits for somebody else's wake-up. In a delta cycle a component
with no new input is not called again (it already acted at that time).

The truth simulator (``sim/truth.py``) is a component with the same methods, driven by the
time master's node (``SimNode``) instead of a participant node: ``update(t_ns)`` at each grant
returns the truth data stamped in (previous grant, ``t_ns``] (GNSS fixes, states,
illumination), ``next_wakeup_ns()`` its own next event (``None``: its events are internal).

Optional work-ahead hook (:class:`WorksAhead`): a component may offer
``precompute(limit_ns)``; its node calls it right after publishing the messages of a grant,
so the work overlaps the other participants' (the truth integrates its next segment there).
It must not change what any ``update`` returns: messages stay held until granted, so a run
with and without the hook gives the same messages (``tests/sim/test_truth.py`` checks it).

Optional narrowing (``input_topics``): a component that takes a message type on only some
of its topics (flight takes the chaser's GNSS fixes, not the target's) names those topics;
:func:`input_topics` is the one place every node, the access control and replay read them
from (its own messages then never reach it: 145,441 target fixes a run, for flight).

Optional grant policy (``wakes_on``): a participant is granted every step by default. One
that names ``wakes_on`` (message types, possibly none) is granted only at the times it
asked for (``next_wakeup_ns``), when a message of those types arrives, at the run's first
grant and at its first grant at the end; its other inputs are delivered at that grant.
It promises that ``update`` at any other time would publish nothing and change nothing
(the ground: GNSS fixes are only stored until a contact), so the run's messages are those
of granting it every step, without ~6,000 empty steps (and their round trips) a run.
:func:`wake_topics` is the one place the nodes read it from.

Optional hint (``poll_period_ns(scenario_data)``, a static method): how long the participant
waits between grants when nothing happens (the flight: its telemetry interval). The zenoh
simulator sends it provisional grants at that period (``tools.runtime.node.SimNode``); a
wrong hint costs round trips, never a message.

What a component needs (configuration, uplink key bytes, random generator, environment
data) is handed to its constructor by the composition root (``tools/runtime/composition.py``);
a component never reads the process environment or a key file itself.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable


@runtime_checkable
class Component(Protocol):
    #: Participant name used in topics and logs ("flight", "ground").
    name: str
    #: Message types it takes (the node subscribes to every topic of each).
    inputs: tuple[type, ...]
    #: Message types it gives.
    outputs: tuple[type, ...]

    def reset(self, t_ns: int) -> None: ...

    def on_message(self, msg) -> None: ...

    def update(self, t_ns: int) -> list: ...

    def next_wakeup_ns(self) -> int | None: ...


def input_topics(component) -> list[str]:
    """The topics a component (or its class) takes: its ``input_topics`` if it names them
    (each must be a topic of one of its ``inputs``), else every topic of every input type."""
    from interfaces import registry

    every = sorted({t for cls in component.inputs for t in registry.topics_of(cls)})
    chosen = getattr(component, "input_topics", None)
    if chosen is None:
        return every
    chosen = sorted(set(chosen))
    stray = [t for t in chosen if t not in every]
    if stray:
        raise ValueError(f"{component.name}: input_topics {stray} are not topics of its inputs")
    return chosen


def wake_topics(component) -> frozenset[str] | None:
    """The input topics whose messages call for a grant of a participant that wakes only when
    due (its ``wakes_on`` types, within :func:`input_topics`), or None: granted every step."""
    from interfaces import registry

    wakes = getattr(component, "wakes_on", None)
    if wakes is None:
        return None
    stray = [cls.__name__ for cls in wakes if cls not in component.inputs]
    if stray:
        raise ValueError(f"{component.name}: wakes_on {stray} are not among its inputs")
    mine = set(input_topics(component))
    return frozenset(t for cls in wakes for t in registry.topics_of(cls) if t in mine)


@runtime_checkable
class WorksAhead(Protocol):
    """Optional: work ahead of the granted time (see the module docstring)."""

    def precompute(self, limit_ns: int) -> None: ...
