"""Time-protocol messages: the simulator's grants, participants' requests, run end.

Conservative time advance (HLA time management / FMI co-simulation master): each
participant tells the simulator the next simulated time at which it must act; the
simulator grants the earliest, delivers everything stamped up to it, and waits for the
request of every participant the grant names before advancing again (a participant that
wakes only when due, ``interfaces.component.wake_topics``, is named at its own times and
when input that wakes it arrives; its other input waits for that grant). The cumulative per-topic publish counts
carried by grants and requests make "everything stamped up to it was delivered" a check,
not a hope, and prove at the end that nothing was lost.
"""
from __future__ import annotations

from interfaces.messages.base import field, message


@message("epg/sim/clock", version=2)
class ClockGrantMsg:
    """Time grant: the participants it names may process every input stamped <= t_ns and act
    at t_ns, and must answer it; every participant receives every grant, in step order."""

    t_ns: int = field("granted simulated time, UTC ns since 1970")
    step: int = field("grant number, from 0")
    epoch_ns: int = field("scenario epoch, UTC ns since 1970")
    end_ns: int = field("scenario end, UTC ns since 1970")
    published: dict = field("cumulative messages published per topic by all nodes, this grant included")
    participants: list[str] = field("the participants that act on this grant and answer it (a participant that "
                               "wakes only when due is left out when it is neither its time nor has input "
                               "that wakes it)")


@message("epg/time/request/{participant}", version=1)
class TimeRequestMsg:
    """A participant finished step ``step`` and asks for its next grant."""

    t_ns: int = field("simulated time of the step just finished, UTC ns")
    participant: str = field("participant name: flight | ground")
    step: int = field("grant number this request answers")
    next_t_ns: int = field("next simulated time the participant must act; -1 = no need")
    sent: int = field("messages (other than this request) the participant published in this step")
    sent_total: dict = field("cumulative messages published per topic by this participant, this request included")


@message("epg/sim/run_end", version=1)
class RunEndMsg:
    """End of the run: totals every recorder must match, or the reason the run was aborted."""

    t_ns: int = field("final simulated time, UTC ns")
    status: str = field("completed | aborted")
    reason: str = field("why the run ended")
    published: dict = field("cumulative messages published per topic by all nodes, this message included")
    steps: int = field("number of grants issued")
