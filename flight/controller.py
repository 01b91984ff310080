"""The chaser's flight software: the EP-Gemini control framework as one component.

Inputs: its own GNSS fixes, illumination, uplink frames, thruster events. Outputs: thrust
commands, telecommand responses, telemetry, phase changes, burn plans, events.

Guidance (closed loop on the onboard mean elements, one firing at a time):

- *raan* (Omega_cor): lower (or raise) a to a hold level sized so J2 and the period
  difference bring Delta Omega and the along-track offset back together in
  ``raan_phase_days``; coast; the reversed series starts at the time solved for the
  along-track offset to arrive at the reserve distance. Every along-track firing is placed
  in orbit so it also builds the relative e-vector of the ellipse.
- *approach* (u_cor): trim the along-track offset below ``approach_distance_km`` and Delta a
  to its drift-free value.
- *ellipse_setup*: i_cor on the relative i-vector (nodes), then e_cor (pairs or the paper's
  operations) with the along-track centring folded into the Delta a goal.
- *circumnavigation*: no firing.

All rules (one axis, <= 15 min, one orbit of charging, battery) are checked by
:class:`flight.scheduler.FiringScheduler` before a command leaves. Time is only the
``t_ns`` passed in; the component wakes at planning times, burn starts/stops and a slow
telemetry cadence (``next_wakeup_ns``).
"""
from __future__ import annotations

import hashlib
import math

import numpy as np

from flight import phases
from flight.battery import Battery, BatteryParams
from flight.blocks import e_cor, i_cor, raan_cor, u_cor
from flight.blocks.common import BurnIntent, along_track_seconds_for_da, along_track_seconds_for_de, along_track_step
from flight.onboard_state import OnboardState
from flight.orbit import TWO_PI, mean_motion, secular_rates
from flight.phases import Phase, PhaseMachine
from flight.scheduler import BurnRequest, FiringScheduler
from flight.targets import Desired, Relative, delta_a_target
from interfaces.astro.constants import G0_M_S2
from interfaces.messages import (BurnPlanMsg, EventMsg, FlightTelemetryMsg, GnssFixMsg, IlluminationMsg,
                                 PhaseChangeMsg, TelecommandResponseMsg, ThrustCommandMsg, ThrusterEventMsg,
                                 UplinkFrameMsg)
from interfaces.timeutil import NS_PER_S, iso_to_ns

DAY_NS = 86_400 * NS_PER_S

#: Guidance settings and their defaults (scenario ``flight.guidance`` overrides them).
GUIDANCE_DEFAULTS = {
    "raan_phase_days": 30.0,       # planned duration of the RAAN phase (coast at the hold level)
    "max_hold_offset_km": 20.0,    # |Delta a hold| limit
    "approach_reserve_km": 25.0,   # along-track offset the RAAN phase aims at (behind/ahead)
    "approach_days": 2.0,          # horizon of u_cor when the offset must still be closed
    "centring_days": 1.0,          # horizon for centring the ellipse in the setup phase
    "setup_lead_days": 1.5,        # expected time from RAAN end to circumnavigation (e-vector aim)
    "setup_days": 1.0,             # expected ellipse-setup duration: the e-vector aim is for its end
    "e_cor_mode": "pair",          # pair | paper
    "double_duty": True,           # place along-track firings to build the e-vector (False: earliest time, as the paper)
    "fix_raan_in_i_cor": True,     # i_cor also nulls the residual Delta Omega (i-vector aim)
    "min_burn_s": 2,               # shorter corrections are not worth a firing
    "da_tol_m": 6.0,               # Delta a tolerance at the end of approach / setup
    "i_tol_deg": 0.0015,           # |i-vector error| tolerance
    "e_tol": 4.0e-5,               # |e-vector error| tolerance
    "centre_tol_km": 1.5,          # ellipse centre along-track tolerance
    "planning_lead_s": 300.0,      # plan a firing this long before it may start
    "telemetry_interval_s": 1800.0,
}


class FlightController:
    """EP-Gemini onboard controller (interfaces.component.Component)."""

    name = "flight"
    inputs = (GnssFixMsg, IlluminationMsg, UplinkFrameMsg, ThrusterEventMsg)
    outputs = (ThrustCommandMsg, TelecommandResponseMsg, FlightTelemetryMsg, PhaseChangeMsg, BurnPlanMsg, EventMsg)

    def __init__(self, scenario_data: dict, rng: np.random.Generator, verifier=None) -> None:
        self.data = scenario_data
        self.rng = rng
        f = scenario_data["flight"]
        ch = scenario_data["chaser"]
        self.g = {**GUIDANCE_DEFAULTS, **(f.get("guidance") or {})}
        self.desired = Desired.from_scenario(f)
        self.epoch_ns = iso_to_ns(scenario_data["scenario"]["epoch_utc"])
        self.commissioning_s = f["commissioning_days"] * 86400.0
        self.approach_distance_m = f["approach_distance_km"] * 1e3
        self.charging_orbits = f["charging_orbits"]
        self.stale_limit_s = f["stale_data_limit_min"] * 60.0
        self.gnss_stale_s = 2 * 5736.0
        th = ch["thruster"]
        self.thrust_n = th["thrust_n"]
        self.max_firing_s = th["max_firing_s"]
        self.isp_s = th["isp_s"]
        self.mass0_kg = ch["mass_kg"]
        self.propellant0_kg = th["total_impulse_n_s"] / (th["isp_s"] * G0_M_S2)
        self.bparams = BatteryParams.from_scenario(ch)
        if verifier is None:
            from flight.telecommand import UplinkVerifier
            from interfaces.keys import load_uplink_key

            up = scenario_data["ground"]["uplink"]
            key = load_uplink_key(env_var=up["key_env"], key_file=up.get("key_file"))
            max_age_s = up.get("max_age_s", self.stale_limit_s)
            verifier = UplinkVerifier(key, up.get("window", 64), int(max_age_s * NS_PER_S), key_id=up["key_id"])
        self.verifier = verifier
        self.reset(self.epoch_ns)

    # ------------------------------------------------------------------ component protocol
    def reset(self, t_ns: int) -> None:
        self.t_ns = t_ns
        self.separation_ns = t_ns
        self.nav = OnboardState(self.stale_limit_s, self.epoch_ns, self.data["gnss"]["rate_s"])
        self.battery = Battery(self.bparams, t_ns)
        self.sched = FiringScheduler(self.max_firing_s, self.charging_orbits, self.bparams.min_soc)
        self.machine = PhaseMachine(t_ns)
        self.outbox: list = []
        self.burn_id = 0
        self.commanded: dict[int, BurnRequest] = {}
        self.started: dict[int, int] = {}
        self.dv_used_m_s = 0.0
        self.dv_by_phase: dict[str, float] = {}
        self.mass_kg = self.mass0_kg
        self.propellant_kg = self.propellant0_kg
        self.n_tc_rejected = 0
        self.n_burns = 0
        self.stale_reported = False
        self.fix_reported = False
        self.next_tm_ns = t_ns
        self.sub = ""               # sub-step inside the phase
        self.transfer: u_cor.AlongTrackTransfer | None = None
        self.queue: list[BurnIntent] = []
        self.wake_hint_ns: int | None = None
        self.retry_ns: int | None = None
        self.paper_op = 1
        self.e_ref_ns = t_ns
        self.tm_now = False

    def on_message(self, msg) -> None:
        if isinstance(msg, GnssFixMsg):
            if msg.spacecraft == "chaser":
                self.nav.set_fix(msg.t_ns, msg.r_gcrf_m, msg.v_gcrf_m_s)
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
            self.next_tm_ns = t_ns + int(self.g["telemetry_interval_s"] * NS_PER_S)
        return out

    def next_wakeup_ns(self) -> int | None:
        t = self.t_ns
        cands = [self.next_tm_ns]
        if self.machine.phase is Phase.COMMISSIONING:
            cands.append(self.separation_ns + int(self.commissioning_s * NS_PER_S))
        for bid, req in self.commanded.items():
            cands += [req.start_ns, req.stop_ns + 60 * NS_PER_S]
        if self.machine.may_fire and not self.commanded and self.nav.have_elements:
            try:
                period = self._rule_period_s()
                earliest = self.sched.earliest_start_ns(t, period) - int(self.g["planning_lead_s"] * NS_PER_S)
                if self.wake_hint_ns is not None:
                    earliest = max(earliest, self.wake_hint_ns)
                if self.retry_ns is not None:
                    earliest = max(earliest, self.retry_ns)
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
            self._burn_executed(req, start, msg.t_ns, msg.dv_m_s)
        elif msg.kind == "refused":
            del self.commanded[msg.burn_id]
            self.sched.pending = None
            self.battery.firings = [f for f in self.battery.firings if f != (req.start_ns, req.stop_ns)]
            self.outbox.append(EventMsg(msg.t_ns, "flight", "warning", "thruster_refused",
                                        f"burn {msg.burn_id} refused by the thruster: {msg.reason}"))
            self.retry_ns = msg.t_ns + 3 * 3600 * NS_PER_S

    def _burn_executed(self, req: BurnRequest, start_ns: int, stop_ns: int, dv_m_s: float) -> None:
        dur = (stop_ns - start_ns) * 1e-9
        accel = dv_m_s / dur if dur > 0 and dv_m_s > 0 else self.thrust_n / self.mass_kg
        self.nav.add_burn(start_ns, stop_ns, req.axis, req.sign * accel)
        self.sched.firing_done(stop_ns)
        self.dv_used_m_s += dv_m_s if dv_m_s > 0 else accel * dur
        ph = self.machine.phase.value
        self.dv_by_phase[ph] = self.dv_by_phase.get(ph, 0.0) + (dv_m_s if dv_m_s > 0 else accel * dur)
        self.n_burns += 1
        self.tm_now = True
        self.outbox.append(EventMsg(stop_ns, "flight", "info", "burn_executed",
                                    f"{req.block} {'+' if req.sign > 0 else '-'}{req.axis} {dur:.0f} s, "
                                    f"dv {dv_m_s:.4f} m/s (total {self.dv_used_m_s:.3f} m/s)"))
        for bid, r in list(self.commanded.items()):
            if r is req:
                del self.commanded[bid]

    def _check_overdue(self, t_ns: int, out: list) -> None:
        """A commanded firing whose 'stopped' never came: assume it flew as commanded."""
        for bid, req in list(self.commanded.items()):
            if t_ns > req.stop_ns + 600 * NS_PER_S:
                out.append(EventMsg(t_ns, "flight", "warning", "burn_unconfirmed",
                                    f"burn {bid}: no 'stopped' event; assuming it flew as commanded"))
                self._burn_executed(req, req.start_ns, req.stop_ns, self.thrust_n / self.mass_kg * req.duration_s)

    def _fix_fresh(self, t_ns: int) -> bool:
        """A GNSS fix recent enough to time a firing in the orbit (two orbits)."""
        return self.nav.fix is not None and (t_ns - self.nav.fix.t_ns) * 1e-9 <= self.gnss_stale_s

    def _check_stale(self, t_ns: int, out: list) -> None:
        fresh_fix = self._fix_fresh(t_ns)
        if self.machine.may_fire and not fresh_fix and not self.fix_reported:
            out.append(EventMsg(t_ns, "flight", "warning", "firing_inhibited_no_gnss",
                                f"no GNSS fix for more than {self.gnss_stale_s / 60:.0f} min: firing stopped"))
            self.fix_reported = True
        elif fresh_fix and self.fix_reported:
            out.append(EventMsg(t_ns, "flight", "info", "gnss_resumed", "GNSS fixes again: firing allowed"))
            self.fix_reported = False
        stale = self.nav.stale(t_ns)
        due = self.nav.have_elements or (t_ns - self.separation_ns) * 1e-9 >= self.commissioning_s
        if stale and due and not self.stale_reported and self.machine.phase is not Phase.CIRCUMNAVIGATION:
            age = self.nav.data_age_s(t_ns)
            out.append(EventMsg(t_ns, "flight", "warning", "firing_inhibited_stale_data",
                                f"uplinked elements {'missing' if math.isinf(age) else f'{age / 60:.0f} min old'} "
                                f"(limit {self.stale_limit_s / 60:.0f} min): firing stopped"))
            self.stale_reported = True
        elif not stale and self.stale_reported:
            out.append(EventMsg(t_ns, "flight", "info", "firing_resumed", "fresh uplinked elements: firing allowed"))
            self.stale_reported = False

    # ------------------------------------------------------------------ guidance
    def _rule_period_s(self) -> float:
        """Orbit period for the charging rule: the longer of the nodal and Keplerian periods,
        plus one minute of margin (the rule must hold whichever period a reviewer uses)."""
        kep = TWO_PI / mean_motion(self.nav.chaser.a_m) if self.nav.chaser is not None else 0.0
        return max(self.nav.period_s(), kep) + 60.0

    def _rel(self, t_ns: int) -> Relative:
        return self.nav.relative_at(t_ns)

    def _accel(self) -> float:
        return self.thrust_n / self.mass_kg

    def _da_star(self, rel: Relative) -> float:
        return delta_a_target(rel, self.desired)

    def _e_need(self, rel: Relative, t_ns: int, t_ref_ns: int) -> tuple[float, float]:
        argp_dot = secular_rates(rel.a_m, 0.0, 0.0, rel.i_rad)[1]
        ex, ey = self.desired.e_vector(rel.i_rad, argp_dot, (t_ref_ns - t_ns) * 1e-9)
        return ex - rel.dex, ey - rel.dey

    def _slope(self, rel: Relative) -> float:
        from flight.targets import drift_slope

        return drift_slope(self.nav.target_at(rel.t_ns))

    def _go(self, to: Phase, t_ns: int, reason: str, out: list) -> None:
        out.append(self.machine.go(to, t_ns, reason))
        self.sub = ""
        self.queue = []
        self.wake_hint_ns = None
        if to is not Phase.RAAN:
            self.transfer = None

    def _phase_logic(self, t_ns: int, out: list) -> None:
        ph = self.machine.phase
        fresh = self.nav.have_elements and not self.nav.stale(t_ns)
        if ph is Phase.COMMISSIONING:
            why = phases.commissioning_done(t_ns, self.separation_ns, self.commissioning_s, fresh)
            if why:
                rel = self._rel(t_ns)
                y_goal = math.copysign(self.g["approach_reserve_km"] * 1e3, rel.along_track_m)
                dur_max = self.g["raan_phase_days"] * 86400.0
                lead_s = self.g["setup_lead_days"] * 86400.0
                if self.g["double_duty"]:
                    hold, dur = raan_cor.plan_hold(
                        rel, y_goal, dur_max, self._slope(rel), self.g["max_hold_offset_km"] * 1e3, self._da_star(rel),
                        lambda coast_s: self._e_need(rel, t_ns, t_ns + int((coast_s + lead_s) * NS_PER_S)),
                        mean_motion(rel.a_m))
                else:
                    hold = raan_cor.hold_level_m(rel, y_goal, dur_max, self._slope(rel),
                                                 self.g["max_hold_offset_km"] * 1e3)
                    dur = dur_max
                self.transfer = u_cor.AlongTrackTransfer("raan_cor", y_goal, dur, self.g["max_hold_offset_km"] * 1e3,
                                                         start_ns=t_ns)
                if (abs(rel.along_track_m) < self.approach_distance_m
                        and abs(math.sin(rel.i_rad) * rel.draan_rad) < math.radians(self.g["i_tol_deg"])):
                    self.transfer.state = "done"     # nothing to correct: straight to the approach
                    plan = (f"; along-track {rel.along_track_m / 1e3:+.1f} km and Delta Omega "
                            f"{math.degrees(rel.draan_rad):+.4f} deg need no RAAN correction")
                else:
                    plan = (f"; hold Delta a {hold / 1e3:+.3f} km for {dur / 86400:.1f} d to bring the along-track "
                            f"offset {rel.along_track_m / 1e3:+.0f} km to {y_goal / 1e3:+.0f} km and Delta Omega "
                            f"{math.degrees(rel.draan_rad):+.4f} deg to ~0")
                self._go(Phase.RAAN, t_ns, why + plan, out)
        elif ph is Phase.APPROACH and fresh and not self.commanded and (self.transfer is None or self.transfer.done):
            rel = self._rel(t_ns)
            why = phases.approach_done(rel.along_track_m, rel.da_m - self._da_star(rel), self.approach_distance_m,
                                       self.g["da_tol_m"] * 2)
            if why:
                self._go(Phase.ELLIPSE_SETUP, t_ns, why, out)
                self.sub = "i"
                self.e_ref_ns = t_ns + int(self.g["setup_days"] * DAY_NS)
        elif (ph is Phase.ELLIPSE_SETUP and fresh and not self.commanded and not self.queue
              and (self.transfer is None or self.transfer.done)):
            rel = self._rel(t_ns)
            nx, ny = i_cor.i_vector_error(rel, self.desired, self.g["fix_raan_in_i_cor"])
            ex, ey = self._e_need(rel, t_ns, self.e_ref_ns)
            why = phases.setup_done(math.hypot(nx, ny), math.hypot(ex, ey), rel.along_track_m,
                                    rel.da_m - self._da_star(rel), math.radians(self.g["i_tol_deg"]),
                                    self.g["e_tol"], self.g["centre_tol_km"] * 1e3, self.g["da_tol_m"])
            if why:
                self._go(Phase.CIRCUMNAVIGATION, t_ns, why, out)

    def _intent(self, t_ns: int, out: list) -> BurnIntent | None:
        ph = self.machine.phase
        rel = self._rel(t_ns)
        n = mean_motion(rel.a_m)
        acc = self._accel()
        mx, mn = self.max_firing_s, self.g["min_burn_s"]
        # along-track deadband: no firing for a Delta a error below the tolerance
        mn_da = max(mn, along_track_seconds_for_da(self.g["da_tol_m"], acc, n))
        i_tol = math.radians(self.g["i_tol_deg"])
        da_star = self._da_star(rel)
        slope = self._slope(rel)
        lead_ns = int(self.g["setup_lead_days"] * DAY_NS)

        def transfer_step(tr: u_cor.AlongTrackTransfer, e_need):
            it, hint = tr.step(rel, t_ns, da_star, e_need, acc, n, mx, mn, mn_da, self.charging_orbits, slope)
            self.wake_hint_ns = hint
            return it

        if ph is Phase.RAAN:
            tr = self.transfer
            t_ref = (tr.end_plan_ns or t_ns) + lead_ns
            it = transfer_step(tr, self._e_need(rel, t_ns, t_ref))
            if tr.done:
                e_need = self._e_need(rel, t_ns, t_ns + lead_ns)
                self._go(Phase.APPROACH, t_ns,
                         f"RAAN corrected: Delta Omega {math.degrees(rel.draan_rad):+.4f} deg, Delta a "
                         f"{rel.da_m:+.1f} m, along-track {rel.along_track_m / 1e3:+.1f} km; e-vector "
                         f"({rel.dex:+.2e}, {rel.dey:+.2e}), still to go ({e_need[0]:+.2e}, {e_need[1]:+.2e})", out)
            return it
        if ph is Phase.APPROACH:
            e_need = self._e_need(rel, t_ns, t_ns + lead_ns)
            if self.transfer is None or self.transfer.done:
                if abs(rel.along_track_m) >= self.approach_distance_m:
                    y_goal = math.copysign(min(self.g["approach_reserve_km"] * 1e3, 0.8 * self.approach_distance_m),
                                           rel.along_track_m)
                    self.transfer = u_cor.AlongTrackTransfer("u_cor", y_goal, self.g["approach_days"] * 86400.0,
                                                             self.g["max_hold_offset_km"] * 1e3)
                else:   # inside the distance: only Delta a to its drift-free value
                    return along_track_step("u_cor", da_star, rel.da_m, e_need, acc, n, mx, mn_da)
            return transfer_step(self.transfer, e_need)
        if ph is Phase.ELLIPSE_SETUP:
            if self.queue:
                return self.queue.pop(0)
            if self.sub == "i":
                it = i_cor.step(rel, self.desired, acc, n, mx, mn, self.g["fix_raan_in_i_cor"], tol_rad=0.5 * i_tol)
                if it is not None:
                    return it
                self.sub = "e"
            e_need = self._e_need(rel, t_ns, self.e_ref_ns)
            if self.transfer is not None and not self.transfer.done:
                return transfer_step(self.transfer, e_need)
            # between e_cor rounds: i-vector drift, Delta a trim, or the next round
            nx, ny = i_cor.i_vector_error(rel, self.desired, self.g["fix_raan_in_i_cor"])
            if math.hypot(nx, ny) > i_tol:
                return i_cor.step(rel, self.desired, acc, n, mx, mn, self.g["fix_raan_in_i_cor"], tol_rad=0.5 * i_tol)
            e_err = math.hypot(*e_need)
            y = rel.along_track_m
            if e_err <= self.g["e_tol"] and abs(y) <= self.g["centre_tol_km"] * 1e3:
                return along_track_step("e_cor", da_star, rel.da_m, e_need, acc, n, mx, mn_da, note="Delta a trim")
            if self.g["e_cor_mode"] == "paper" and e_err > self.g["e_tol"]:
                ops = e_cor.paper_operation(e_need, 1 if y < 0 else 2, acc, n, rel.a_m, mx)
                if ops:
                    self.queue = ops[1:]
                    return ops[0]
            half = along_track_seconds_for_de(0.5 * e_err, acc, n, rel.a_m, mx) if e_err > self.g["e_tol"] else 0.0
            self.transfer = u_cor.AlongTrackTransfer("e_cor", 0.0, self.g["centring_days"] * 86400.0, 300.0,
                                                     min_first_da_m=2.0 * acc * half / n)
            return transfer_step(self.transfer, e_need)
        return None

    def _maybe_fire(self, t_ns: int, out: list) -> None:
        if self.commanded or self.sched.pending is not None:
            return
        period = self._rule_period_s()
        earliest = self.sched.earliest_start_ns(t_ns, period)
        if t_ns < earliest - int(self.g["planning_lead_s"] * NS_PER_S):
            return
        if self.retry_ns is not None and t_ns < self.retry_ns:
            return
        it = self._intent(t_ns, out)
        if it is None:
            return
        n = self.nav.u_rate_rad_s()
        not_before = max(earliest, t_ns + 60 * NS_PER_S, it.not_before_ns or 0)
        if it.axis == "S" and it.block in ("raan_cor", "u_cor") and not self.g["double_duty"]:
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
            self.retry_ns = t_ns + int((period if v.rule == "battery" else 600.0) * NS_PER_S)
            if it.note.startswith("op"):
                self.queue.insert(0, it)
            return
        self.burn_id += 1
        self.sched.commit(req)
        self.battery.add_firing(req.start_ns, req.stop_ns)
        self.commanded[self.burn_id] = req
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
            rel = self._rel(t_ns)
            de = math.hypot(cha.ex, cha.ey) - math.hypot(tgt.ex, tgt.ey)
            vals = (rel.da_m, de, rel.dex, rel.dey, rel.di_rad, rel.draan_rad, rel.du_rad)
            age = self.nav.data_age_s(t_ns)
            y = rel.along_track_m
        else:
            vals, age, y = (0.0,) * 7, 0.0, 0.0
        errs = {}
        if have:
            nx, ny = i_cor.i_vector_error(rel, self.desired, self.g["fix_raan_in_i_cor"])
            ex, ey = self._e_need(rel, t_ns, self.e_ref_ns if self.machine.phase is Phase.ELLIPSE_SETUP else t_ns)
            errs = {"da_err_m": rel.da_m - self._da_star(rel), "i_vec_err_rad": math.hypot(nx, ny),
                    "e_vec_err_m": rel.a_m * math.hypot(ex, ey)}
        return FlightTelemetryMsg(t_ns, self.machine.phase.value, self.battery.soc, self.dv_used_m_s,
                                  self.propellant_kg, *vals, have, age, **errs,
                                  along_track_m=y, n_tc_rejected=self.n_tc_rejected, n_burns=self.n_burns,
                                  n_burns_refused=self.sched.refusals,
                                  firing_inhibited=bool(have and self.nav.stale(t_ns)) or not have)
