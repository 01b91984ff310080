"""Approach guidance (u_cor): close the along-track offset below ``approach_distance_km`` and
trim Delta a to its drift-free value.

Normally only a trim (the RAAN transfer arrives at the reserve distance). If the offset is
still outside the approach distance an along-track transfer aims
:data:`APPROACH_GOAL_FRACTION` of the way in (at most the reserve) within ``approach_days``.
Each firing is placed where it also moves the e-vector toward the ellipse's (double duty).
The phase ends, when idle, once inside the distance with Delta a within twice ``da_tol_m``.
"""
from __future__ import annotations

import math

from flight import phases
from flight.blocks import u_cor
from flight.blocks.common import BurnIntent, along_track_step
from flight.guidance.base import GuidanceContext, PhaseGuidance, Sizing
from flight.phases import Phase
from flight.targets import Relative

#: A transfer inside the approach distance aims this fraction of it (margin for its errors).
APPROACH_GOAL_FRACTION = 0.8
#: Delta a tolerance at the end of the approach, in units of ``da_tol_m`` (the setup trims it).
APPROACH_DA_TOL_FACTOR = 2


class ApproachGuidance(PhaseGuidance):
    phase = Phase.APPROACH

    def __init__(self, ctx: GuidanceContext) -> None:
        super().__init__(ctx)
        self.transfer: u_cor.AlongTrackTransfer | None = None

    def intent(self, rel: Relative, t_ns: int) -> BurnIntent | None:
        ctx, cfg = self.ctx, self.ctx.cfg
        sz = Sizing.of(ctx, rel)
        e_need = ctx.e_need(rel, t_ns, t_ns + cfg.setup_lead_ns)
        if self.transfer is None or self.transfer.done:
            if abs(rel.along_track_m) >= ctx.approach_distance_m:
                y_goal = math.copysign(min(cfg.approach_reserve_m, APPROACH_GOAL_FRACTION * ctx.approach_distance_m),
                                       rel.along_track_m)
                self.transfer = u_cor.AlongTrackTransfer("u_cor", y_goal, cfg.approach_s, cfg.max_hold_offset_m,
                                                         top_up=True)
            else:   # inside the distance: only Delta a to its drift-free value
                return along_track_step("u_cor", ctx.da_star(rel), rel.da_m, e_need, sz.accel_m_s2, sz.n_rad_s,
                                        sz.max_s, sz.min_da_s)
        return self._transfer_step(self.transfer, rel, t_ns, e_need, sz)

    def done(self, rel: Relative, t_ns: int) -> str | None:
        return phases.approach_done(rel.along_track_m, rel.da_m - self.ctx.da_star(rel), self.ctx.approach_distance_m,
                                    self.ctx.cfg.da_tol_m * APPROACH_DA_TOL_FACTOR)

    @property
    def idle(self) -> bool:
        return self.transfer is None or self.transfer.done
