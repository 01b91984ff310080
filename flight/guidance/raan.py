"""RAAN phase guidance (Omega_cor): one along-track transfer that undoes Delta Omega and Delta u.

The commissioning drift leaves Delta Omega and the along-track offset both proportional to
the integral of Delta a (about 383 deg of Delta u per deg of Delta Omega), so one transfer
(series to a hold level, coast, reversed series) brings both back. Planned once, at the
end of commissioning (:meth:`RaanGuidance.plan`): the hold level is the shallowest that
reaches the reserve ``approach_reserve_km`` in ``raan_phase_days`` or, with double duty, the
deeper one whose firings also build the whole e-vector change (:func:`raan_cor.plan_hold`).
The phase ends when the transfer has no firing left (checked right after planning).
The series is closed loop on the onboard Delta a until the reversed series, coast included
(``top_up``): a firing that delivered less than booked (a misfire the thruster did not see,
found when an uplink corrects Delta a) is made up by more firings of the series.
"""
from __future__ import annotations

import math

from flight.blocks import raan_cor, u_cor
from flight.blocks.common import BurnIntent
from flight.guidance.base import DoneCheck, GuidanceContext, PhaseGuidance, Sizing
from flight.orbit import mean_motion
from flight.phases import Phase
from flight.targets import Relative
from interfaces.timeutil import NS_PER_S


class RaanGuidance(PhaseGuidance):
    phase = Phase.RAAN
    done_check = DoneCheck.AFTER_PLANNING

    def __init__(self, ctx: GuidanceContext, transfer: u_cor.AlongTrackTransfer) -> None:
        super().__init__(ctx)
        self.transfer = transfer

    @classmethod
    def plan(cls, ctx: GuidanceContext, rel: Relative, t_ns: int) -> tuple["RaanGuidance", str]:
        """The guidance for the phase starting at ``t_ns`` and the plan in words."""
        cfg = ctx.cfg
        y_goal = math.copysign(cfg.approach_reserve_m, rel.along_track_m)
        dur_max = cfg.raan_phase_s
        lead_s = cfg.setup_lead_s
        if cfg.double_duty:
            hold, dur = raan_cor.plan_hold(
                rel, y_goal, dur_max, ctx.slope(rel), cfg.max_hold_offset_m, ctx.da_star(rel),
                lambda coast_s: ctx.e_need(rel, t_ns, t_ns + int((coast_s + lead_s) * NS_PER_S)),
                mean_motion(rel.a_m))
        else:
            hold = raan_cor.hold_level_m(rel, y_goal, dur_max, ctx.slope(rel), cfg.max_hold_offset_m)
            dur = dur_max
        transfer = u_cor.AlongTrackTransfer("raan_cor", y_goal, dur, cfg.max_hold_offset_m, start_ns=t_ns, top_up=True)
        if (abs(rel.along_track_m) < ctx.approach_distance_m
                and abs(math.sin(rel.i_rad) * rel.draan_rad) < cfg.i_tol_rad):
            transfer.state = u_cor.TransferState.DONE     # nothing to correct: straight to the approach
            text = (f"; along-track {rel.along_track_m / 1e3:+.1f} km and Delta Omega "
                    f"{math.degrees(rel.draan_rad):+.4f} deg need no RAAN correction")
        else:
            text = (f"; hold Delta a {hold / 1e3:+.3f} km for {dur / 86400:.1f} d to bring the along-track "
                    f"offset {rel.along_track_m / 1e3:+.0f} km to {y_goal / 1e3:+.0f} km and Delta Omega "
                    f"{math.degrees(rel.draan_rad):+.4f} deg to ~0")
        return cls(ctx, transfer), text

    def intent(self, rel: Relative, t_ns: int) -> BurnIntent | None:
        tr = self.transfer
        t_ref = (tr.end_plan_ns or t_ns) + self.ctx.cfg.setup_lead_ns
        return self._transfer_step(tr, rel, t_ns, self.ctx.e_need(rel, t_ns, t_ref), Sizing.of(self.ctx, rel))

    def done(self, rel: Relative, t_ns: int) -> str | None:
        if not self.transfer.done:
            return None
        e_need = self.ctx.e_need(rel, t_ns, t_ns + self.ctx.cfg.setup_lead_ns)
        return (f"RAAN corrected: Delta Omega {math.degrees(rel.draan_rad):+.4f} deg, Delta a "
                f"{rel.da_m:+.1f} m, along-track {rel.along_track_m / 1e3:+.1f} km; e-vector "
                f"({rel.dex:+.2e}, {rel.dey:+.2e}), still to go ({e_need[0]:+.2e}, {e_need[1]:+.2e})")

    @property
    def idle(self) -> bool:
        return self.transfer.done
