"""All message types; ``ALL_TYPES`` is the one list the registry is built from."""
from interfaces.messages.clock import ClockGrantMsg, RunEndMsg, TimeRequestMsg
from interfaces.messages.command import ThrustCancelMsg, ThrustCommandMsg
from interfaces.messages.event import EventMsg
from interfaces.messages.flight import BurnPlanMsg, FlightTelemetryMsg, PhaseChangeMsg, TelecommandResponseMsg
from interfaces.messages.ground import ContactMsg, DownlinkMsg, MeanElementsEstimateMsg, UplinkFrameMsg
from interfaces.messages.state import GnssFixMsg, IlluminationMsg, RelativeStateMsg, ThrusterEventMsg, TruthFiringMsg, TruthStateMsg

__all__ = [
    "BurnPlanMsg", "ClockGrantMsg", "ContactMsg", "DownlinkMsg", "EventMsg", "FlightTelemetryMsg",
    "GnssFixMsg", "IlluminationMsg", "MeanElementsEstimateMsg", "PhaseChangeMsg", "RelativeStateMsg",
    "RunEndMsg", "TelecommandResponseMsg", "ThrustCancelMsg", "ThrustCommandMsg", "ThrusterEventMsg", "TimeRequestMsg",
    "TruthFiringMsg", "TruthStateMsg", "UplinkFrameMsg", "ALL_TYPES",
]

#: Every message type of the system, in one explicit tuple (the registry's source).
ALL_TYPES = (
    ClockGrantMsg, RunEndMsg, TimeRequestMsg, ThrustCommandMsg, ThrustCancelMsg, EventMsg, BurnPlanMsg, FlightTelemetryMsg,
    PhaseChangeMsg, TelecommandResponseMsg, ContactMsg, DownlinkMsg, MeanElementsEstimateMsg, UplinkFrameMsg,
    GnssFixMsg, IlluminationMsg, RelativeStateMsg, ThrusterEventMsg, TruthStateMsg, TruthFiringMsg,
)
