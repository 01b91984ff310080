"""Events (F Prime style): severity, id, text; one per rejection or notable change."""
from __future__ import annotations

from interfaces.messages.base import field, message


@message("epg/{source}/event", version=1)
class EventMsg:
    """An event from a component."""

    t_ns: int = field("time, UTC ns since 1970")
    source: str = field("sim | flight | ground")
    severity: str = field("info | warning | error")
    event_id: str = field("stable event identifier, e.g. tc_rejected_bad_mac")
    text: str = field("human-readable text")
