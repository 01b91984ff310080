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


@message("epg/flight/thrust_cancel", version=1)
class ThrustCancelMsg:
    """Withdraw a commanded firing that has not started (inputs went stale before its start).

    The thruster answers with a ``cancelled`` :class:`ThrusterEventMsg` (nothing flies), or,
    if the firing has already started or is unknown, with a ``sim`` warning event and no
    change (the firing then reports ``started``/``stopped`` as usual).
    """

    t_ns: int = field("time the cancel is sent, UTC ns since 1970 (before the firing's start)")
    burn_id: int = field("burn id of the ThrustCommandMsg to withdraw")
    reason: str = field("why: stale_data | no_gnss")
