"""Which topics a component takes (interfaces.component.input_topics): every node, the access
control and replay read them from one function."""
import types

import pytest

from interfaces import topics
from interfaces.component import input_topics
from interfaces.messages import GnssFixMsg
from tools.runtime import composition, credentials


def test_flight_takes_the_chasers_gnss_fixes_only_and_may_not_subscribe_to_the_targets():
    flight = composition.participant_class("flight")
    ins = input_topics(flight)
    assert topics.GNSS["chaser"] in ins and topics.GNSS["target"] not in ins
    assert topics.GNSS["target"] in input_topics(composition.participant_class("ground"))
    may = credentials.consumed_topics("flight")
    assert topics.GNSS["chaser"] in may and topics.GNSS["target"] not in may
    # the target's fixes still count as consumed (the ground's), so the delta-cycle rule is unchanged
    assert topics.GNSS["target"] in composition.consumed_topics()


def test_a_component_without_a_narrowing_takes_every_topic_of_its_inputs():
    c = types.SimpleNamespace(name="x", inputs=(GnssFixMsg,))
    assert input_topics(c) == sorted(topics.GNSS.values())


def test_a_narrowing_to_a_topic_of_no_input_is_refused_by_name():
    c = types.SimpleNamespace(name="x", inputs=(GnssFixMsg,), input_topics=(topics.UPLINK,))
    with pytest.raises(ValueError, match="x: input_topics .*epg/ground/uplink.* not topics of its inputs"):
        input_topics(c)


def test_wake_topics_say_who_is_granted_every_step_and_what_wakes_the_others():
    from interfaces.component import wake_topics
    from interfaces.messages import UplinkFrameMsg

    assert composition.wake_topics() == {"flight": None, "ground": frozenset()}   # ground: only its own times
    c = types.SimpleNamespace(name="x", inputs=(GnssFixMsg,), input_topics=(topics.GNSS["chaser"],),
                              wakes_on=(GnssFixMsg,))
    assert wake_topics(c) == {topics.GNSS["chaser"]}          # within what it takes
    c.wakes_on = (UplinkFrameMsg,)
    with pytest.raises(ValueError, match="x: wakes_on .*UplinkFrameMsg.* not among its inputs"):
        wake_topics(c)


def test_each_component_takes_its_ports_from_the_one_light_declaration():
    from sim.truth import TruthSimulator

    for name, cls in (("sim", TruthSimulator), ("flight", composition.participant_class("flight")),
                      ("ground", composition.participant_class("ground"))):
        ports = composition.ports_of(name)
        assert issubclass(cls, ports) and cls.name == ports.name == name
        for attr in ("inputs", "input_topics", "outputs", "wakes_on"):
            assert attr not in vars(cls), (name, attr)   # declared once, in the ports module
            assert getattr(cls, attr, None) == getattr(ports, attr, None)


def test_routing_a_bundle_imports_no_physics():
    """A flight process routes its first publication without the simulator's or the ground's
    modules (before the ports, that import cost 0.25-0.4 s on the grant chain)."""
    import subprocess
    import sys

    code = ("import sys; from tools.runtime.credentials import bundle_receivers, access_control; "
            "bundle_receivers('epg/flight/telemetry'); access_control(); "
            "print(sorted(m for m in ('numba', 'scipy', 'sim.truth', 'ground.component', 'flight.controller') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
