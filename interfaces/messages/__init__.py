"""All message types. Importing this package registers every one of them."""
from interfaces.messages.clock import ClockGrantMsg, RunEndMsg, TimeRequestMsg
from interfaces.messages.command import ThrustCommandMsg
from interfaces.messages.event import EventMsg
from interfaces.messages.flight import BurnPlanMsg, FlightTelemetryMsg, PhaseChangeMsg, TelecommandResponseMsg
from interfaces.messages.ground import ContactMsg, DownlinkMsg, MeanElementsEstimateMsg, UplinkFrameMsg
from interfaces.messages.state import GnssFixMsg, IlluminationMsg, RelativeStateMsg, ThrusterEventMsg, TruthStateMsg

__all__ = [
    "BurnPlanMsg", "ClockGrantMsg", "ContactMsg", "DownlinkMsg", "EventMsg", "FlightTelemetryMsg",
    "GnssFixMsg", "IlluminationMsg", "MeanElementsEstimateMsg", "PhaseChangeMsg", "RelativeStateMsg",
    "RunEndMsg", "TelecommandResponseMsg", "ThrustCommandMsg", "ThrusterEventMsg", "TimeRequestMsg",
    "TruthStateMsg", "UplinkFrameMsg",
]
