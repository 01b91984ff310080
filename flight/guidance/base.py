"""What every phase's guidance shares: the interface, the onboard context, the sizing of a step.

One guidance object per firing phase (Basilisk's one-module-per-task, F´'s components):
:class:`flight.guidance.raan.RaanGuidance`, :class:`~flight.guidance.approach.ApproachGuidance`,
:class:`~flight.guidance.setup.EllipseSetupGuidance` and
:class:`~flight.guidance.keeping.KeepingGuidance`. Each answers two questions from the onboard
relative mean elements ``rel`` (:class:`flight.targets.Relative`) at ``t_ns``:

- ``intent(rel, t_ns) -> BurnIntent | None``: the next firing it wants (the controller times
  it in the orbit and the scheduler checks the firing rules), or none now;
- ``done(rel, t_ns) -> str | None``: the reason to leave the phase, or None to stay.

``done_check`` says when the controller asks ``done``: right after planning
(:attr:`DoneCheck.AFTER_PLANNING`: the RAAN phase ends when its transfer has no firing left)
or at every update with fresh data, nothing commanded and the guidance ``idle``
(:attr:`DoneCheck.WHEN_IDLE`: approach and setup end when on target).
"""
from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Callable

from flight.blocks.common import BurnIntent, along_track_seconds_for_da
from flight.blocks.u_cor import AlongTrackTransfer
from flight.guidance.config import GuidanceConfig
from flight.onboard_state import OnboardState
from flight.orbit import mean_motion, secular_rates
from flight.phases import Phase
from flight.targets import Desired, Relative, delta_a_target, drift_slope
from interfaces.messages import EventMsg


class DoneCheck(enum.Enum):
    """When the controller asks a guidance whether its phase is over."""

    AFTER_PLANNING = "after_planning"
    WHEN_IDLE = "when_idle"


@dataclass(frozen=True)
class GuidanceContext:
    """The onboard knowledge and the fixed settings every guidance reads.

    ``accel_m_s2`` returns the current thrust acceleration (thrust / current mass, m/s^2).
    """

    nav: OnboardState
    desired: Desired
    cfg: GuidanceConfig
    max_firing_s: float
    charging_orbits: float
    approach_distance_m: float
    accel_m_s2: Callable[[], float]

    def da_star(self, rel: Relative) -> float:
        """Delta a to hold once the along-track offset is where it should be (m)."""
        return delta_a_target(rel, self.desired)

    def e_need(self, rel: Relative, t_ns: int, t_ref_ns: int) -> tuple[float, float]:
        """Relative e-vector change wanted now for the desired phase at ``t_ref_ns``
        (the J2 rotation in between taken out)."""
        argp_dot = secular_rates(rel.a_m, 0.0, 0.0, rel.i_rad)[1]
        ex, ey = self.desired.e_vector(rel.i_rad, argp_dot, (t_ref_ns - t_ns) * 1e-9)
        return ex - rel.dex, ey - rel.dey

    def slope(self, rel: Relative) -> float:
        """d(along-track drift)/d(Delta a) (1/s) at the target's state."""
        return drift_slope(self.nav.target_at(rel.t_ns))


@dataclass(frozen=True, slots=True)
class Sizing:
    """Firing-size limits for one planning step: thrust acceleration (m/s^2), mean motion
    (rad/s), longest and shortest firing (s), shortest firing for a Delta a trim (s: below
    ``da_tol_m`` the along-track deadband fires nothing)."""

    accel_m_s2: float
    n_rad_s: float
    max_s: float
    min_s: float
    min_da_s: float

    @classmethod
    def of(cls, ctx: GuidanceContext, rel: Relative) -> "Sizing":
        n = mean_motion(rel.a_m)
        acc = ctx.accel_m_s2()
        mn = ctx.cfg.min_burn_s
        return cls(acc, n, ctx.max_firing_s, mn, max(mn, along_track_seconds_for_da(ctx.cfg.da_tol_m, acc, n)))


class PhaseGuidance:
    """Base class of the phase guidance objects (see the module docstring)."""

    phase: Phase
    done_check: DoneCheck = DoneCheck.WHEN_IDLE

    def __init__(self, ctx: GuidanceContext) -> None:
        self.ctx = ctx
        #: earliest useful planning time the last transfer step asked for (ns), or None
        self.wake_hint_ns: int | None = None
        #: events raised while planning (the controller sends them)
        self.events: list = []

    def drain_events(self) -> list:
        out, self.events = self.events, []
        return out

    def intent(self, rel: Relative, t_ns: int) -> BurnIntent | None:
        raise NotImplementedError

    def done(self, rel: Relative, t_ns: int) -> str | None:
        raise NotImplementedError

    def urgent_intent(self, rel: Relative, t_ns: int) -> BurnIntent | None:
        """A firing to try even when nothing else may be planned (a suspect thruster before its
        probe time): collision avoidance. None: nothing urgent (the default)."""
        return None

    @property
    def idle(self) -> bool:
        """Nothing in progress (no transfer under way, nothing queued)."""
        return True

    def on_refused(self, intent: BurnIntent) -> None:
        """The scheduler refused ``intent`` (rules): keep it if it belongs to a fixed sequence."""

    def on_interrupted(self, t_ns: int) -> None:
        """A firing sequence was interrupted: inputs went stale or a commanded firing will not
        fly (withdrawn, refused by the thruster). A sequence whose later firings only make
        sense right after the earlier ones (an e_cor pair's second half, the paper's
        operations) is dropped, to be planned again from fresh data."""

    def e_reference_ns(self, t_ns: int) -> int:
        """Time the e-vector aim refers to (telemetry's e-vector error)."""
        return t_ns

    def _transfer_step(self, tr: AlongTrackTransfer, rel: Relative, t_ns: int, e_need: tuple[float, float],
                       sz: Sizing) -> BurnIntent | None:
        tops = tr.n_top_ups
        it, hint = tr.step(rel, t_ns, self.ctx.da_star(rel), e_need, sz.accel_m_s2, sz.n_rad_s, sz.max_s,
                           sz.min_s, sz.min_da_s, self.ctx.charging_orbits, self.ctx.slope(rel))
        self.wake_hint_ns = hint
        if tr.n_top_ups > tops and it is not None:
            self.events.append(EventMsg(t_ns, "flight", "warning", "transfer_top_up",
                                        f"{tr.block}: {it.note} (a firing delivered less than booked): "
                                        f"the series resumes"))
        return it
