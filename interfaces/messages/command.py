"""Commands from the flight software to the chaser's actuators (as seen by the simulator)."""
from __future__ import annotations

from interfaces.messages.base import field, message


@message("epg/flight/thrust", version=1)
class ThrustCommandMsg:
    """One firing: constant thrust along one axis of the chaser's own RSW frame."""

    t_ns: int = field("time the command is sent, UTC ns since 1970")
    burn_id: int = field("unique, increasing burn id")
    start_ns: int = field("firing start, UTC ns since 1970 (>= t_ns)")
    stop_ns: int = field("firing stop, UTC ns since 1970")
    axis: str = field("R | S | W (chaser RSW frame)")
    sign: int = field("+1 or -1")
    thrust_n: float = field("thrust magnitude (N)")
    block: str = field("maneuver block that planned it: raan_cor | u_cor | i_cor | e_cor")
