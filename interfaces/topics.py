"""Every topic (zenoh key expression) of the system, derived from the message registry.

Use :func:`interfaces.registry.topic_of` on a message to get its topic; the constants
here are for subscribers.
"""
from interfaces import messages as m
from interfaces.registry import topics_of

ROOT = "epg/**"
CLOCK = m.ClockGrantMsg.TOPIC
RUN_END = m.RunEndMsg.TOPIC
TIME_REQUEST = {p: t for p, t in zip(("flight", "ground"), topics_of(m.TimeRequestMsg))}
GNSS = {s: t for s, t in zip(("target", "chaser"), topics_of(m.GnssFixMsg))}
TRUTH = {s: t for s, t in zip(("target", "chaser"), topics_of(m.TruthStateMsg))}
ILLUMINATION = m.IlluminationMsg.TOPIC
RELATIVE = m.RelativeStateMsg.TOPIC
THRUSTER = m.ThrusterEventMsg.TOPIC
TRUTH_FIRING = m.TruthFiringMsg.TOPIC
THRUST = m.ThrustCommandMsg.TOPIC
THRUST_CANCEL = m.ThrustCancelMsg.TOPIC
UPLINK = m.UplinkFrameMsg.TOPIC
TC_RESPONSE = m.TelecommandResponseMsg.TOPIC
TELEMETRY = m.FlightTelemetryMsg.TOPIC
PHASE = m.PhaseChangeMsg.TOPIC
#: A participant's provisional grants (the time protocol's, ``tools.runtime.node``): sent by the
#: simulator to that participant alone, inside its bundle; never a logged message.
PROVISIONAL = "epg/sim/provisional/{participant}"
#: Liveliness tokens: epg/alive/<process> (sim, flight, ground, recorder).
ALIVE = "epg/alive/{name}"
