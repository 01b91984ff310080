"""Ellipse-setup guidance: i_cor on the relative i-vector, then e_cor with the centring.

Steps (:class:`SetupStep`): first cross-track firings at the nodes until the i-vector
(Delta i, sin i Delta Omega) is within half of ``i_tol_deg``; then e_cor rounds aimed at
the e-vector wanted ``setup_days`` after the phase began (J2 rotation taken out): ``pair``
(an along-track transfer whose first firing does half of the e-vector change, the reversed
one the other half, the along-track centring folded in) or the paper's three-firing
operations; between rounds an i-vector touch-up or a Delta a trim. The phase ends, when
idle, with the i-vector, e-vector, centre and Delta a all within their tolerances.
"""
from __future__ import annotations

import enum
import math

from flight import phases
from flight.blocks import e_cor, i_cor, u_cor
from flight.blocks.common import BurnIntent, along_track_seconds_for_de, along_track_step
from flight.guidance.base import GuidanceContext, PhaseGuidance, Sizing
from flight.guidance.config import ECorMode
from flight.phases import Phase
from flight.targets import Relative
from interfaces.messages import EventMsg

#: |Delta a hold| limit of an e_cor transfer (m): a pair's half-orbit Delta a, not a drift.
E_COR_MAX_OFFSET_M = 300.0
#: i_cor fires until the i-vector error is below this fraction of ``i_tol_deg``.
I_COR_AIM_FRACTION = 0.5


class SetupStep(enum.Enum):
    I_COR = "i_cor"
    E_COR = "e_cor"


class EllipseSetupGuidance(PhaseGuidance):
    phase = Phase.ELLIPSE_SETUP

    def __init__(self, ctx: GuidanceContext, t_ns: int, centre_to_keeping: bool = False) -> None:
        """``centre_to_keeping``: keeping follows (enabled), so a long setup may hand the centre
        and Delta a over to it (``GuidanceConfig.setup_handover_days``)."""
        super().__init__(ctx)
        self.t_start_ns = t_ns
        self.centre_to_keeping = centre_to_keeping
        self.step = SetupStep.I_COR
        self.e_ref_ns = t_ns + ctx.cfg.setup_ns
        self.transfer: u_cor.AlongTrackTransfer | None = None
        self.queue: list[BurnIntent] = []

    def e_reference_ns(self, t_ns: int) -> int:
        return self.e_ref_ns

    def _i_cor(self, rel: Relative, sz: Sizing) -> BurnIntent | None:
        cfg = self.ctx.cfg
        return i_cor.step(rel, self.ctx.desired, sz.accel_m_s2, sz.n_rad_s, sz.max_s, sz.min_s, cfg.fix_raan_in_i_cor,
                          tol_rad=I_COR_AIM_FRACTION * cfg.i_tol_rad)

    def intent(self, rel: Relative, t_ns: int) -> BurnIntent | None:
        ctx, cfg = self.ctx, self.ctx.cfg
        sz = Sizing.of(ctx, rel)
        if self.queue:
            return self.queue.pop(0)
        if self.step is SetupStep.I_COR:
            it = self._i_cor(rel, sz)
            if it is not None:
                return it
            self.step = SetupStep.E_COR
        e_need = ctx.e_need(rel, t_ns, self.e_ref_ns)
        if self.transfer is not None and not self.transfer.done:
            return self._transfer_step(self.transfer, rel, t_ns, e_need, sz)
        # between e_cor rounds: i-vector drift, Delta a trim, or the next round
        nx, ny = i_cor.i_vector_error(rel, ctx.desired, cfg.fix_raan_in_i_cor)
        if math.hypot(nx, ny) > cfg.i_tol_rad:
            return self._i_cor(rel, sz)
        e_err = math.hypot(*e_need)
        y = rel.along_track_m
        if e_err <= cfg.e_tol and abs(y) <= cfg.centre_tol_m:
            return along_track_step("e_cor", ctx.da_star(rel), rel.da_m, e_need, sz.accel_m_s2, sz.n_rad_s, sz.max_s,
                                    sz.min_da_s, note="Delta a trim")
        if cfg.e_cor_mode is ECorMode.PAPER and e_err > cfg.e_tol:
            ops = e_cor.paper_operation(e_need, 1 if y < 0 else 2, sz.accel_m_s2, sz.n_rad_s, rel.a_m, sz.max_s)
            if ops:
                self.queue = ops[1:]
                return ops[0]
        half = (along_track_seconds_for_de(0.5 * e_err, sz.accel_m_s2, sz.n_rad_s, rel.a_m, sz.max_s)
                if e_err > cfg.e_tol else 0.0)
        self.transfer = u_cor.AlongTrackTransfer("e_cor", 0.0, cfg.centring_s, E_COR_MAX_OFFSET_M,
                                                 min_first_da_m=2.0 * sz.accel_m_s2 * half / sz.n_rad_s)
        return self._transfer_step(self.transfer, rel, t_ns, e_need, sz)

    def done(self, rel: Relative, t_ns: int) -> str | None:
        ctx, cfg = self.ctx, self.ctx.cfg
        nx, ny = i_cor.i_vector_error(rel, ctx.desired, cfg.fix_raan_in_i_cor)
        ex, ey = ctx.e_need(rel, t_ns, self.e_ref_ns)
        i_err, e_err, da_err = math.hypot(nx, ny), math.hypot(ex, ey), rel.da_m - ctx.da_star(rel)
        why = phases.setup_done(i_err, e_err, rel.along_track_m, da_err, cfg.i_tol_rad, cfg.e_tol, cfg.centre_tol_m,
                                cfg.da_tol_m)
        if why or not self.centre_to_keeping or cfg.setup_handover_days <= 0.0 or \
                t_ns - self.t_start_ns < cfg.setup_handover_ns:
            return why
        return phases.setup_handover(i_err, e_err, rel.along_track_m, da_err, cfg.i_tol_rad, cfg.e_tol,
                                     (t_ns - self.t_start_ns) / 86400e9)

    @property
    def idle(self) -> bool:
        return not self.queue and (self.transfer is None or self.transfer.done)

    def on_refused(self, intent: BurnIntent) -> None:
        if intent.note.startswith("op"):    # a paper operation's firing: keep the sequence
            self.queue.insert(0, intent)

    def on_interrupted(self, t_ns: int) -> None:
        """Drop a half-flown e_cor round (the queued firings of a paper operation, or a pair
        transfer past its first firing): its second half was sized and placed for the orbit
        right after the first, and the along-track offset and e-vector have moved since
        (a 300 m Delta a hold drifts ~2.8 km per orbit). The next round starts from fresh data."""
        tr = self.transfer
        if self.queue or (tr is not None and not tr.done and tr.state is not u_cor.TransferState.START):
            self.events.append(EventMsg(t_ns, "flight", "info", "e_cor_replanned",
                                        f"e_cor round interrupted ({len(self.queue)} queued firing(s), transfer "
                                        f"{tr.state.value if tr is not None else 'none'}): planned again from fresh data"))
            self.queue = []
            self.transfer = None
