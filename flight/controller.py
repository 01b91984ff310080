"""The chaser's flight software: the EP-Gemini control framework as one component.

Inputs: its own GNSS fixes, illumination, uplink frames, thruster events. Outputs: thrust
commands, telecommand responses, telemetry, phase changes, burn plans, events.

The controller does dispatch, firing and telemetry only. Guidance (closed loop on the
onboard mean elements, one firing at a time) is one object per firing phase in
:mod:`flight.guidance` (``intent(rel, t_ns)``, ``done(rel, t_ns)``):

- *raan* (:class:`~flight.guidance.raan.RaanGuidance`, Omega_cor): one along-track transfer
  whose hold level brings Delta Omega and the along-track offset back together, every firing
  placed to also build the relative e-vector of the ellipse;
- *approach* (:class:`~flight.guidance.approach.ApproachGuidance`, u_cor): trim the
  along-track offset below ``approach_distance_km`` and Delta a to its drift-free value;
- *ellipse_setup* (:class:`~flight.guidance.setup.EllipseSetupGuidance`): i_cor, then e_cor
  with the along-track centring folded into the Delta a goal;
- *circumnavigation*: no firing, or with ``flight.keeping`` the
  :class:`~flight.guidance.keeping.KeepingGuidance` (e/i deadband by i-vector resets, centre
  and Delta a trims, collision-risk guard).

All rules (one axis, <= 15 min, one orbit of charging, battery) are checked by
:class:`flight.scheduler.FiringScheduler` before a command leaves. Every firing is judged by
:class:`flight.thruster_health.ThrusterHealth` (the thruster's delta-v report, then the
change of the uplinked mean elements): a firing is booked as what it delivered, and a
thruster with several ineffective firings in a row is suspect (no firing but a probe after
a back-off) until a probe works. Time is only the
``t_ns`` passed in; the component wakes at planning times, burn starts/stops and a slow
telemetry cadence (``next_wakeup_ns``).
"""
from __future__ import annotations

import hashlib
import math

import numpy as np

from flight import phases
from flight.battery import Battery, BatteryParams
from flight.blocks import i_cor
from flight.blocks.common import BurnIntent
from flight.guidance.approach import ApproachGuidance
from flight.guidance.base import DoneCheck, GuidanceContext, PhaseGuidance
from flight.guidance.config import DAY_S, GuidanceConfig, KeepingConfig
from flight.guidance.keeping import KeepingGuidance
from flight.guidance.raan import RaanGuidance
from flight.guidance.setup import EllipseSetupGuidance
from flight.onboard_state import OnboardState
from flight.orbit import TWO_PI, apply_burn, mean_motion, propagate
from flight.phases import Phase, PhaseMachine
from flight.ports import FlightPorts
from flight.scheduler import BurnRequest, FiringScheduler
from flight.targets import Desired, Relative, relative
from flight.thruster_health import NO_EFFECT_FRACTION, SHORT_FRACTION, BookedFiring, ThrusterHealth
from interfaces.astro.constants import G0_M_S2
from interfaces.messages import (BurnPlanMsg, EventMsg, FlightTelemetryMsg, GnssFixMsg, IlluminationMsg,
                                 PhaseChangeMsg, TelecommandResponseMsg, ThrustCancelMsg, ThrustCommandMsg,
                                 ThrusterEventMsg, UplinkFrameMsg)
from interfaces.timeutil import NS_PER_S, iso_to_ns

#: A GNSS fix older than this many orbits cannot time a firing in the orbit: firing stops.
GNSS_STALE_ORBITS = 2.0
#: Margin added to the orbit period for the charging rule (s): the rule must hold whichever
#: period (nodal, Keplerian) a reviewer uses.
RULE_PERIOD_MARGIN_S = 60.0
#: A command is sent at least this long before its firing starts (s).
MIN_COMMAND_LEAD_S = 60
#: Wait this long after a commanded stop for the thruster's 'stopped' event (wake-up, s)...
STOP_EVENT_WAIT_S = 60
#: ...and assume the firing flew as commanded when none came this long after the stop (s).
BURN_CONFIRM_TIMEOUT_S = 600
#: After the scheduler refuses a firing, plan again after this long (s; a battery refusal
#: waits one orbit instead): a refusal must not start a delta-cycle loop.
REFUSAL_RETRY_S = 600.0
#: After the thruster itself refuses a firing, plan again after this long (s: 3 h, just over
#: one ground-contact interval of 175 min, so fresh elements are in).
THRUSTER_REFUSAL_RETRY_S = 3 * 3600
#: A rejected GNSS fix is warned about at most once in this long (s; the count is in telemetry).
FIX_WARNING_INTERVAL_S = 3600


class FlightController(FlightPorts):
    """EP-Gemini onboard controller (interfaces.component.Component; its ports: ``flight/ports.py``)."""

    @staticmethod
    def poll_period_ns(scenario_data) -> int:
        """How long this component waits between grants when nothing happens (ns): its
        telemetry interval, where most of its grants fall. A hint for the time protocol's
        provisional grants (``tools.runtime.node.SimNode``), which it changes no message of."""
        return GuidanceConfig.from_section(scenario_data["flight"].get("guidance")).telemetry_interval_ns

    def __init__(self, scenario_data: dict, rng: np.random.Generator, *, verifier) -> None:
        self.data = scenario_data
        self.rng = rng
        f = scenario_data["flight"]
        ch = scenario_data["chaser"]
        #: the one place the guidance settings are built (the typed scenario can replace the source)
        self.cfg = GuidanceConfig.from_section(f.get("guidance"))
        self.keeping = KeepingConfig.from_section(f.get("keeping"))
        self.desired = Desired.from_scenario(f)
        self.epoch_ns = iso_to_ns(scenario_data["scenario"]["epoch_utc"])
        self.commissioning_s = f["commissioning_days"] * DAY_S
        self.approach_distance_m = f["approach_distance_km"] * 1e3
        self.charging_orbits = f["charging_orbits"]
        self.stale_limit_s = f["stale_data_limit_min"] * 60.0
        th = ch["thruster"]
        self.thrust_n = th["thrust_n"]
        self.max_firing_s = th["max_firing_s"]
        self.isp_s = th["isp_s"]
        self.mass0_kg = ch["mass_kg"]
        self.propellant0_kg = th["total_impulse_n_s"] / (th["isp_s"] * G0_M_S2)
        self.bparams = BatteryParams.from_scenario(ch)
        #: the uplink verifier, with the run's key, from the composition (flight reads no key itself)
        self.verifier = verifier
        self.reset(self.epoch_ns)

    # ------------------------------------------------------------------ component protocol
    def reset(self, t_ns: int) -> None:
        self.t_ns = t_ns
        self.separation_ns = t_ns
        self.nav = OnboardState(self.stale_limit_s, self.epoch_ns, self.data["gnss"]["rate_s"])
        self.battery = Battery(self.bparams, t_ns)
        self.sched = FiringScheduler(self.max_firing_s, self.charging_orbits, self.bparams.min_soc)
        self.machine = PhaseMachine(t_ns, firing_phases=phases.KEEPING_FIRING_PHASES if self.keeping.enabled
                                    else phases.FIRING_PHASES)
        self.ctx = GuidanceContext(self.nav, self.desired, self.cfg, self.max_firing_s, self.charging_orbits,
                                   self.approach_distance_m, self._accel)
        #: the current phase's guidance (None while no firing phase runs)
        self.guidance: PhaseGuidance | None = None
        self.outbox: list = []
        self.burn_id = 0
        self.commanded: dict[int, BurnRequest] = {}
        self.started: dict[int, int] = {}
        #: commanded firings withdrawn (ThrustCancelMsg sent), waiting for the 'cancelled' event
        self.cancelling: set[int] = set()
        self.dv_used_m_s = 0.0
        self.dv_by_phase: dict[str, float] = {}
        self.mass_kg = self.mass0_kg
        self.propellant_kg = self.propellant0_kg
        self.n_tc_rejected = 0
        self.n_burns = 0
        self.stale_reported = False
        self.fix_reported = False
        self.fix_warned_ns: int | None = None
        self.next_tm_ns = t_ns
        self.retry_ns: int | None = None
        self.tm_now = False
        self.health = ThrusterHealth()

    def on_message(self, msg) -> None:
        if isinstance(msg, GnssFixMsg):
            if msg.spacecraft == "chaser":
                why = self.nav.set_fix(msg.t_ns, msg.r_gcrf_m, msg.v_gcrf_m_s)
                if why is not None and (self.fix_warned_ns is None
                                        or msg.t_ns - self.fix_warned_ns >= FIX_WARNING_INTERVAL_S * NS_PER_S):
                    self.fix_warned_ns = msg.t_ns
                    self.outbox.append(EventMsg(max(self.t_ns, msg.t_ns), "flight", "warning", "gnss_fix_rejected",
                                                f"GNSS fix rejected: {why} ({self.nav.n_fixes_rejected} so far; "
                                                f"warned at most once per {FIX_WARNING_INTERVAL_S // 60} min)"))
        elif isinstance(msg, IlluminationMsg):
            self.battery.set_sunlit(msg.t_ns, msg.sunlit_fraction)
        elif isinstance(msg, UplinkFrameMsg):
            self._on_uplink(msg)
        elif isinstance(msg, ThrusterEventMsg):
            self._on_thruster(msg)

    def update(self, t_ns: int) -> list:
        self.t_ns = t_ns
        out, self.outbox = self.outbox, []
        self.battery.advance(t_ns)
        self._check_overdue(t_ns, out)
        self._check_stale(t_ns, out)
        self._phase_logic(t_ns, out)
        if self.machine.may_fire and not self.nav.stale(t_ns) and self._fix_fresh(t_ns):
            self._maybe_fire(t_ns, out)
        if self.tm_now or t_ns >= self.next_tm_ns or any(isinstance(m, (PhaseChangeMsg, ThrustCommandMsg)) for m in out):
            self.tm_now = False
            out.append(self._telemetry(t_ns))
            self.next_tm_ns = t_ns + self.cfg.telemetry_interval_ns
        return out

    def next_wakeup_ns(self) -> int | None:
        t = self.t_ns
        cands = [self.next_tm_ns]
        if self.machine.phase is Phase.COMMISSIONING:
            cands.append(self.separation_ns + int(self.commissioning_s * NS_PER_S))
        for bid, req in self.commanded.items():
            cands += [req.start_ns, req.stop_ns + STOP_EVENT_WAIT_S * NS_PER_S]
        if self.commanded:
            cands += self._inputs_expire_ns()
        if self.machine.may_fire and not self.commanded and self.nav.have_elements:
            try:
                period = self._rule_period_s()
                earliest = self.sched.earliest_start_ns(t, period) - self.cfg.planning_lead_ns
                hint = self.guidance.wake_hint_ns if self.guidance is not None else None
                if hint is not None:
                    earliest = max(earliest, hint)
                if self.retry_ns is not None:
                    earliest = max(earliest, self.retry_ns)
                if self.health.suspect:
                    probe = self.health.wake_ns()
                    earliest = None if probe is None else max(earliest, probe)
                cands.append(earliest)
            except ValueError:
                pass
        cands = [c for c in cands if c is not None and c > t]
        return min(cands) if cands else None

    # ------------------------------------------------------------------ inputs
    def _on_uplink(self, msg: UplinkFrameMsg) -> None:
        now = max(self.t_ns, msg.t_ns)
        try:
            frame = bytes.fromhex(msg.frame_hex)
        except ValueError:
            frame = b""
            ok, reason, payload = False, "malformed", None
            self.outbox.append(EventMsg(now, "flight", "warning", "tc_rejected_malformed", "uplink frame is not hex"))
        else:
            ok, reason, payload = self.verifier.verify(frame, now)
            self.outbox.extend(self.verifier.drain_events())
        if ok:
            try:
                self.nav.set_uplink(payload)
            except (KeyError, TypeError, ValueError) as exc:
                ok, reason = False, f"bad_elements: {exc}"
                self.outbox.append(EventMsg(now, "flight", "warning", "tc_rejected_bad_elements",
                                            f"uplink frame seq {msg.frame_seq}: elements refused ({exc})"))
            else:
                inn = self.nav.innovation
                if inn is not None:     # a clean chaser estimate: judge the firings before it
                    self.health.on_innovation(now, inn.epoch_ns, inn.d_rel, inn.a_m, inn.i_rad, inn.sigma_rel)
                    self._health_events(self.outbox)
        if not ok:
            self.n_tc_rejected += 1
        self.outbox.append(TelecommandResponseMsg(now, msg.frame_seq, ok, "ok" if ok else reason,
                                                  hashlib.sha256(frame).hexdigest()))

    def _on_thruster(self, msg: ThrusterEventMsg) -> None:
        req = self.commanded.get(msg.burn_id)
        self.mass_kg = msg.mass_kg or self.mass_kg
        self.propellant_kg = msg.propellant_kg
        if req is None:
            return
        if msg.kind == "started":
            self.started[msg.burn_id] = msg.t_ns
        elif msg.kind == "stopped":
            start = self.started.pop(msg.burn_id, req.start_ns)
            self._burn_executed(msg.burn_id, req, start, msg.t_ns, msg.dv_m_s)
        elif msg.kind == "cancelled":
            self._release(msg.burn_id, req, msg.t_ns)
            self.outbox.append(EventMsg(msg.t_ns, "flight", "info", "burn_cancelled",
                                        f"burn {msg.burn_id} withdrawn before its start ({msg.reason})"))
        elif msg.kind == "refused":
            self._release(msg.burn_id, req, msg.t_ns)
            self.outbox.append(EventMsg(msg.t_ns, "flight", "warning", "thruster_refused",
                                        f"burn {msg.burn_id} refused by the thruster: {msg.reason}"))
            self.retry_ns = msg.t_ns + THRUSTER_REFUSAL_RETRY_S * NS_PER_S

    def _burn_executed(self, bid: int, req: BurnRequest, start_ns: int, stop_ns: int, dv_m_s: float) -> None:
        """Book a finished firing as what the thruster reports it delivered.

        The planned delta-v is ``F / m * T_commanded``; a report below ``NO_EFFECT_FRACTION``
        of it books nothing (no burn in the onboard state, nothing added to ``dv_used``:
        event ``burn_no_effect``), one below ``SHORT_FRACTION`` books the short arc with the
        reported acceleration (event ``burn_short``). Either way the firing counts for the
        charging rule (the scheduler's ``firing_done``: the valve and heater were on, and the
        battery model already drew the firing's power) and the guidance re-plans from the
        onboard state, which holds only what was delivered. The firing then waits for the
        orbit's verdict (:class:`flight.thruster_health.ThrusterHealth`).
        """
        dur = (stop_ns - start_ns) * 1e-9
        planned = self._accel() * req.duration_s
        ratio = dv_m_s / planned if planned > 0 else 1.0
        accel = dv_m_s / dur if dur > 0 else 0.0
        self.sched.firing_done(stop_ns)
        sgn = '+' if req.sign > 0 else '-'
        booked = None
        if ratio < NO_EFFECT_FRACTION or accel <= 0.0:
            self.outbox.append(EventMsg(stop_ns, "flight", "warning", "burn_no_effect",
                                        f"burn {bid} {req.block} {sgn}{req.axis} {dur:.0f} s: thruster reports dv "
                                        f"{dv_m_s:.4f} m/s of {planned:.4f} planned; booked as no firing, "
                                        f"guidance re-plans"))
        else:
            if self.nav.chaser is not None:
                s0 = self.nav.chaser_at(start_ns)
                booked = BookedFiring(bid, start_ns, stop_ns, apply_burn(s0, start_ns, stop_ns, req.sign * accel,
                                                                         req.axis), propagate(s0, stop_ns))
            self.nav.add_burn(start_ns, stop_ns, req.axis, req.sign * accel)
            self.dv_used_m_s += dv_m_s
            ph = self.machine.phase.value
            self.dv_by_phase[ph] = self.dv_by_phase.get(ph, 0.0) + dv_m_s
            self.n_burns += 1
            if ratio < SHORT_FRACTION:
                self.outbox.append(EventMsg(stop_ns, "flight", "warning", "burn_short",
                                            f"burn {bid} {req.block}: thruster reports dv {dv_m_s:.4f} m/s, "
                                            f"{ratio:.0%} of the {planned:.4f} planned; booked as delivered"))
            self.outbox.append(EventMsg(stop_ns, "flight", "info", "burn_executed",
                                        f"{req.block} {sgn}{req.axis} {dur:.0f} s, "
                                        f"dv {dv_m_s:.4f} m/s (total {self.dv_used_m_s:.3f} m/s)"))
        self.health.on_report(stop_ns, bid, ratio, booked)
        self._health_events(self.outbox)
        self.tm_now = True
        del self.commanded[bid]

    def _health_events(self, out: list) -> None:
        """Send the health monitor's events (telemetry at once when the thruster's state changes)."""
        evs = self.health.drain_events()
        if any(e.event_id in ("thruster_suspect", "thruster_recovered") for e in evs):
            self.tm_now = True
        out.extend(evs)

    def _check_overdue(self, t_ns: int, out: list) -> None:
        """A commanded firing whose 'stopped' never came: assume it flew as commanded."""
        for bid, req in list(self.commanded.items()):
            if t_ns > req.stop_ns + BURN_CONFIRM_TIMEOUT_S * NS_PER_S:
                out.append(EventMsg(t_ns, "flight", "warning", "burn_unconfirmed",
                                    f"burn {bid}: no 'stopped' event; assuming it flew as commanded"))
                self._burn_executed(bid, req, req.start_ns, req.stop_ns, self.thrust_n / self.mass_kg * req.duration_s)

    @property
    def gnss_stale_s(self) -> float:
        """Age (s) beyond which a GNSS fix no longer times a firing: two orbits, from the
        onboard period (mean elements, or the last fix's radius before the first uplink)."""
        return GNSS_STALE_ORBITS * self.nav.period_s()

    def _fix_fresh(self, t_ns: int) -> bool:
        """A GNSS fix recent enough to time a firing in the orbit (``gnss_stale_s``)."""
        return self.nav.fix is not None and (t_ns - self.nav.fix.t_ns) * 1e-9 <= self.gnss_stale_s

    def _release(self, bid: int, req: BurnRequest, t_ns: int) -> None:
        """A commanded firing that will not fly (refused, cancelled): free its scheduler and
        battery bookings; a half-flown firing sequence is re-planned from fresh data; a probe
        that did not fly is no health verdict."""
        del self.commanded[bid]
        self.health.on_refused(bid)
        self.cancelling.discard(bid)
        self.sched.pending = None
        self.battery.firings = [f for f in self.battery.firings if f != (req.start_ns, req.stop_ns)]
        self._interrupt_guidance(t_ns, self.outbox)

    def _interrupt_guidance(self, t_ns: int, out: list) -> None:
        """Tell the guidance its firing sequence was interrupted (it may drop a half pair)."""
        if self.guidance is not None:
            self.guidance.on_interrupted(t_ns)
            out.extend(self.guidance.drain_events())

    def _inputs_expire_ns(self) -> list[int]:
        """When the uplinked elements and the GNSS fix stop being good enough to fire (ns):
        wake-ups, so that a commanded firing is withdrawn before its start."""
        out = []
        if self.nav.have_elements:
            out.append(self.nav.target.t_ns + int(self.stale_limit_s * NS_PER_S) + 1)
        if self.nav.fix is not None:
            out.append(self.nav.fix.t_ns + int(self.gnss_stale_s * NS_PER_S) + 1000)
        return out

    def _cancel_commanded(self, t_ns: int, reason: str, out: list) -> None:
        """Withdraw every commanded firing that has not started (``ThrustCancelMsg``); the
        bookings are freed when the thruster answers 'cancelled' (a firing that started anyway
        is then confirmed by its 'stopped' as usual)."""
        for bid, req in sorted(self.commanded.items()):
            if bid in self.started or bid in self.cancelling or t_ns >= req.start_ns:
                continue
            self.cancelling.add(bid)
            out.append(ThrustCancelMsg(t_ns, bid, reason))
            out.append(EventMsg(t_ns, "flight", "warning", f"burn_cancelled_{reason}",
                                f"burn {bid} ({req.block} {'+' if req.sign > 0 else '-'}{req.axis} "
                                f"{req.duration_s} s, start in {(req.start_ns - t_ns) * 1e-9:.0f} s) withdrawn: "
                                f"{'uplinked elements stale' if reason == 'stale_data' else 'no fresh GNSS fix'}"))

    def _check_stale(self, t_ns: int, out: list) -> None:
        fresh_fix = self._fix_fresh(t_ns)
        if self.commanded:
            if self.nav.have_elements and self.nav.stale(t_ns):
                self._cancel_commanded(t_ns, "stale_data", out)
            elif not fresh_fix:
                self._cancel_commanded(t_ns, "no_gnss", out)
        if self.machine.may_fire and not fresh_fix and not self.fix_reported:
            out.append(EventMsg(t_ns, "flight", "warning", "firing_inhibited_no_gnss",
                                f"no GNSS fix for more than {self.gnss_stale_s / 60:.0f} min: firing stopped"))
            self.fix_reported = True
            self._interrupt_guidance(t_ns, out)
        elif fresh_fix and self.fix_reported:
            out.append(EventMsg(t_ns, "flight", "info", "gnss_resumed", "GNSS fixes again: firing allowed"))
            self.fix_reported = False
        stale = self.nav.stale(t_ns)
        due = self.nav.have_elements or (t_ns - self.separation_ns) * 1e-9 >= self.commissioning_s
        watched = self.machine.phase is not Phase.CIRCUMNAVIGATION or self.machine.may_fire
        if stale and due and not self.stale_reported and watched:
            age = self.nav.data_age_s(t_ns)
            out.append(EventMsg(t_ns, "flight", "warning", "firing_inhibited_stale_data",
                                f"uplinked elements {'missing' if math.isinf(age) else f'{age / 60:.0f} min old'} "
                                f"(limit {self.stale_limit_s / 60:.0f} min): firing stopped"))
            self.stale_reported = True
            self._interrupt_guidance(t_ns, out)
        elif not stale and self.stale_reported:
            out.append(EventMsg(t_ns, "flight", "info", "firing_resumed", "fresh uplinked elements: firing allowed"))
            self.stale_reported = False

    # ------------------------------------------------------------------ guidance dispatch
    def _rule_period_s(self) -> float:
        """Orbit period for the charging rule: the longer of the nodal and Keplerian periods,
        plus ``RULE_PERIOD_MARGIN_S`` (the rule must hold whichever period a reviewer uses)."""
        kep = TWO_PI / mean_motion(self.nav.chaser.a_m) if self.nav.chaser is not None else 0.0
        return max(self.nav.period_s(), kep) + RULE_PERIOD_MARGIN_S

    def _rel(self, t_ns: int) -> Relative:
        return self.nav.relative_at(t_ns)

    def _accel(self) -> float:
        return self.thrust_n / self.mass_kg

    def _guidance_for(self, phase: Phase, t_ns: int) -> PhaseGuidance | None:
        """A fresh guidance object for a phase entered at ``t_ns`` (None: no firing)."""
        if phase is Phase.APPROACH:
            return ApproachGuidance(self.ctx)
        if phase is Phase.ELLIPSE_SETUP:
            return EllipseSetupGuidance(self.ctx, t_ns, centre_to_keeping=self.keeping.enabled)
        if phase is Phase.CIRCUMNAVIGATION and self.keeping.enabled:
            return KeepingGuidance(self.ctx, self.keeping, t_ns)
        return None

    def _go(self, to: Phase, t_ns: int, reason: str, out: list, guidance: PhaseGuidance | None = None) -> None:
        out.append(self.machine.go(to, t_ns, reason))
        self.guidance = guidance if guidance is not None else self._guidance_for(to, t_ns)

    def _end_phase(self, t_ns: int, reason: str, out: list) -> None:
        """The current guidance is done: on to the next phase of the machine."""
        (to,) = phases.EDGES[self.machine.phase]
        self._go(to, t_ns, reason, out)

    def _phase_logic(self, t_ns: int, out: list) -> None:
        ph = self.machine.phase
        fresh = self.nav.have_elements and not self.nav.stale(t_ns)
        if ph is Phase.COMMISSIONING:
            why = phases.commissioning_done(t_ns, self.separation_ns, self.commissioning_s, fresh)
            if why:
                guidance, plan = RaanGuidance.plan(self.ctx, self._rel(t_ns), t_ns)
                self._go(Phase.RAAN, t_ns, why + plan, out, guidance)
            return
        g = self.guidance
        if g is not None and g.done_check is DoneCheck.WHEN_IDLE and fresh and not self.commanded and g.idle:
            why = g.done(self._rel(t_ns), t_ns)
            if why:
                self._end_phase(t_ns, why, out)

    def _intent(self, t_ns: int, out: list, urgent_only: bool = False) -> BurnIntent | None:
        """The current guidance's next firing; a phase that ends while planning ends here.
        ``urgent_only``: only a firing the guidance must try whatever the thruster's health
        (collision avoidance, ``PhaseGuidance.urgent_intent``)."""
        g = self.guidance
        if g is None:
            return None
        rel = self._rel(t_ns)
        it = g.urgent_intent(rel, t_ns) if urgent_only else g.intent(rel, t_ns)
        out.extend(g.drain_events())
        if urgent_only:
            return it
        if g.done_check is DoneCheck.AFTER_PLANNING:
            why = g.done(rel, t_ns)
            if why:
                self._end_phase(t_ns, why, out)
        return it

    def _maybe_fire(self, t_ns: int, out: list) -> None:
        if self.commanded or self.sched.pending is not None:
            return
        period = self._rule_period_s()
        earliest = self.sched.earliest_start_ns(t_ns, period)
        if t_ns < earliest - self.cfg.planning_lead_ns:
            return
        if self.retry_ns is not None and t_ns < self.retry_ns:
            return
        # thruster suspect: no firing before the probe time but collision avoidance
        urgent_only = not self.health.may_plan(t_ns)
        g = self.guidance
        it = self._intent(t_ns, out, urgent_only)
        if it is None:
            return
        n = self.nav.u_rate_rad_s()
        not_before = max(earliest, t_ns + MIN_COMMAND_LEAD_S * NS_PER_S, it.not_before_ns or 0)
        if it.axis == "S" and it.block in ("raan_cor", "u_cor") and not self.cfg.double_duty:
            start = -(-not_before // NS_PER_S) * NS_PER_S     # paper: the series fires when allowed
        else:
            start = self.nav.time_at_u((it.u_center_rad - 0.5 * n * it.duration_s) % TWO_PI, not_before)
        if start is None:
            return
        req = BurnRequest(it.block, it.axis, it.sign, start, int(it.duration_s), it.note)
        v = self.sched.check(req, t_ns, period, self.battery)
        if not v.ok:
            out.append(EventMsg(t_ns, "flight", "warning", f"burn_refused_{v.rule}",
                                f"{it.block} {'+' if it.sign > 0 else '-'}{it.axis} {it.duration_s} s at "
                                f"{req.start_ns}: refused ({v.text})"))
            # do not ask again at once (a refusal must not start a delta-cycle loop)
            self.retry_ns = t_ns + int((period if v.rule == "battery" else REFUSAL_RETRY_S) * NS_PER_S)
            if g is not None:
                g.on_refused(it)
            return
        self.burn_id += 1
        self.sched.commit(req)
        self.battery.add_firing(req.start_ns, req.stop_ns)
        self.commanded[self.burn_id] = req
        self.health.on_commanded(self.burn_id, t_ns)
        self._health_events(out)
        if urgent_only:
            out.append(EventMsg(t_ns, "flight", "warning", "avoidance_while_suspect",
                                f"burn {self.burn_id}: collision avoidance with the thruster suspect "
                                f"(before its probe time; the firing is the probe)"))
        dv = self._accel() * req.duration_s
        out.append(ThrustCommandMsg(t_ns, self.burn_id, req.start_ns, req.stop_ns, req.axis, req.sign,
                                    self.thrust_n, req.block))
        out.append(BurnPlanMsg(t_ns, req.block, 1, dv, req.start_ns,
                               f"burn {self.burn_id}: {'+' if req.sign > 0 else '-'}{req.axis} {req.duration_s} s "
                               f"centred at u={math.degrees(it.u_center_rad):.1f} deg; {it.note}; {v.text}"))

    # ------------------------------------------------------------------ telemetry
    def _telemetry(self, t_ns: int) -> FlightTelemetryMsg:
        have = self.nav.have_elements
        if have:
            tgt, cha = self.nav.target_at(t_ns), self.nav.chaser_at(t_ns)
            rel = relative(tgt, cha)        # (= self._rel(t_ns))
            de = math.hypot(cha.ex, cha.ey) - math.hypot(tgt.ex, tgt.ey)
            vals = (rel.da_m, de, rel.dex, rel.dey, rel.di_rad, rel.draan_rad, rel.du_rad)
            age = self.nav.data_age_s(t_ns)
            y = rel.along_track_m
        else:
            vals, age, y = (0.0,) * 7, 0.0, 0.0
        errs = {}
        if have:
            nx, ny = i_cor.i_vector_error(rel, self.desired, self.cfg.fix_raan_in_i_cor)
            t_ref = self.guidance.e_reference_ns(t_ns) if self.guidance is not None else t_ns
            ex, ey = self.ctx.e_need(rel, t_ns, t_ref)
            errs = {"da_err_m": rel.da_m - self.ctx.da_star(rel), "i_vec_err_rad": math.hypot(nx, ny),
                    "e_vec_err_m": rel.a_m * math.hypot(ex, ey)}
        return FlightTelemetryMsg(t_ns, self.machine.phase.value, self.battery.soc, self.dv_used_m_s,
                                  self.propellant_kg, *vals, have, age, **errs,
                                  along_track_m=y, n_tc_rejected=self.n_tc_rejected, n_burns=self.n_burns,
                                  n_burns_refused=self.sched.refusals, n_gnss_rejected=self.nav.n_fixes_rejected,
                                  firing_inhibited=bool(have and self.nav.stale(t_ns)) or not have,
                                  thruster_suspect=self.health.suspect,
                                  n_burns_ineffective=self.health.n_ineffective)
