"""The flight controller's ports: what it takes from the bus and what it publishes.

Class attributes only, importable without the guidance (see ``sim/ports.py`` for why);
:class:`flight.controller.FlightController` inherits them: one declaration.
"""
from interfaces import topics
from interfaces.messages import (BurnPlanMsg, EventMsg, FlightTelemetryMsg, GnssFixMsg, IlluminationMsg,
                                 PhaseChangeMsg, TelecommandResponseMsg, ThrustCancelMsg, ThrustCommandMsg,
                                 ThrusterEventMsg, UplinkFrameMsg)


class FlightPorts:
    name = "flight"
    inputs = (GnssFixMsg, IlluminationMsg, UplinkFrameMsg, ThrusterEventMsg)
    #: GNSS fixes of the chaser only (the target's are the ground's): interfaces.component.input_topics
    input_topics = (topics.GNSS["chaser"], topics.ILLUMINATION, topics.UPLINK, topics.THRUSTER)
    outputs = (ThrustCommandMsg, ThrustCancelMsg, TelecommandResponseMsg, FlightTelemetryMsg, PhaseChangeMsg,
               BurnPlanMsg, EventMsg)
