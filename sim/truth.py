"""The truth simulator component: both spacecraft, the chaser's thrust, GNSS, illumination.

A :class:`interfaces.component.Component` (the time master's): the node calls ``on_message``
with thrust commands and ``update(t_ns)`` with each grant; it returns every message stamped
in (previous grant, t_ns], in time order. GNSS fixes come from :mod:`sim.sensors.gnss`. Integration stops exactly
at every commanded thrust switch (no step quantisation); samples (GNSS fixes, truth log,
illumination) come from the propagator at their exact times.

Integration segments are fixed by the truth alone: hour boundaries from the epoch and the
thrust switches, never the grant times, so the trajectory does not depend on when the
participants wake up. That lets the simulator integrate ahead (``precompute``, the
protocol's optional work-ahead hook, called by the node right after it publishes a grant, so over zenoh it overlaps the participants'
work; a runner with a worker thread does the same work in steps, see "work-ahead in
steps" below) and hold the messages until they are granted. A thrust command for a time already
integrated rolls the truth back to the start of the segment that holds its start and
integrates again (messages already released are not sent twice).

Frames and units: states in GCRF, SI; ``y = [r (m), v (m/s), mass (kg)]``; time as
integer UTC ns since 1970, converted to seconds since the scenario epoch only for the
propagator.
"""
from __future__ import annotations

import bisect
import collections
import dataclasses
import math

import numpy as np

from interfaces import codec
from interfaces.astro.constants import G0_M_S2
from interfaces.astro.frames import cross_rows as _rows_cross
from interfaces.astro.frames import rsw_matrix
from interfaces.deployment import deployment_states
from interfaces.messages import (EventMsg, IlluminationMsg, RelativeStateMsg, ThrustCancelMsg,
                                 ThrustCommandMsg, ThrusterEventMsg, TruthFiringMsg, TruthStateMsg)
from interfaces.scenario_config import MissionConfig
from interfaces.timeutil import NS_PER_S
from sim.ports import TruthPorts
from sim.dynamics.propagator import SpacecraftPhysical, ThrustSpec, propagate_together
from sim.sensors.gnss import GnssReceivers

AXES = {"R": 0, "S": 1, "W": 2}
SPACECRAFT = ("target", "chaser")


@dataclasses.dataclass
class _Burn:
    cmd: ThrustCommandMsg         # what the truth flies (faults applied: level, stop)
    started: bool = False
    dv_m_s: float = 0.0
    isp_s: float | None = None    # truth Isp (None: nominal)
    direction_rsw: tuple | None = None  # truth thrust direction (None: exactly along the axis)
    reported_dv_m_s: float | None = None  # delta-v the thruster reports (None: the real one)
    mass_start_kg: float = 0.0    # truth chaser mass at the start (set when it starts)


@dataclasses.dataclass(frozen=True)
class _Snapshot:
    """Truth at the start of an integrated segment (a rollback point)."""

    t_ns: int
    y: dict
    burns: tuple
    rng_states: dict  # GNSS noise generators: a re-integration draws the same noise for the same fix


#: Integration segments end at least every hour (and at every thrust switch).
SEGMENT_NS = 3600 * NS_PER_S


def initial_states(cfg: MissionConfig) -> dict[str, np.ndarray]:
    """Truth state vectors ``[r, v, mass]`` at the epoch (``interfaces.deployment``)."""
    return {name: np.concatenate([r, v, [getattr(cfg, name).mass_kg]]) for name, (r, v) in deployment_states(cfg).items()}


def physical(cfg: MissionConfig, name: str) -> SpacecraftPhysical:
    s = getattr(cfg, name)
    return SpacecraftPhysical(mass_kg=s.mass_kg, drag_area_m2=s.drag_area_m2, cd=s.cd,
                              srp_area_m2=s.srp_area_m2, cr=s.cr)


def firing_physical(cfg: MissionConfig, plan) -> SpacecraftPhysical | None:
    """The chaser's properties while a firing executes, under an ``attitude_drag`` fault
    (``interfaces.faults.AttitudeDrag``: thrust-pointing areas; ``cfg`` is the truth config,
    whose chaser areas are the charging ones); None without one."""
    from interfaces.faults import AttitudeDrag

    faults = plan.faults.of(AttitudeDrag) if plan is not None else []
    if not faults:
        return None
    f = faults[-1]
    base = physical(cfg, "chaser")
    return dataclasses.replace(base, drag_area_m2=f.firing_drag_area_m2,
                               srp_area_m2=f.firing_srp_area_m2 if f.firing_srp_area_m2 is not None
                               else base.srp_area_m2)


class TruthSimulator(TruthPorts):
    """Truth orbits of target and chaser, thruster, GNSS receivers and illumination (its
    ports: ``sim/ports.py``)."""

    #: How far beyond the granted time the work-ahead integrates (ns). One segment by default;
    #: a runner with a worker thread raises it (``tools/runtime/work_ahead.py``). The horizon
    #: never changes the messages (segments are the truth's own; a thrust command for a time
    #: already integrated rolls back), only how much a rollback re-integrates.
    work_ahead_ns = SEGMENT_NS
    #: Encode each segment's message bodies where it is integrated (``interfaces.codec.prepare``):
    #: set in the zenoh simulator process, whose node thread is on the grant chain while the
    #: worker thread integrates; in one process the worker is the slower, so not there.
    prepare_bodies = False

    def __init__(self, config: MissionConfig, epoch_ns: int, rngs: dict[str, np.random.Generator],
                 propagators: dict, plan=None) -> None:
        """``plan``: the run's faults and drawn dispersions (``interfaces.faults.RunPlan``; None:
        nominal); ``config`` is then ``plan.truth_config`` (the drawn values)."""
        self.config = config
        self.plan = plan
        self.epoch_ns = epoch_ns
        self.prop = propagators  # {"target": P, "chaser": P[, "chaser_firing": P (attitude_drag)]}
        self.gnss = GnssReceivers.from_scenario(config.gnss, epoch_ns, rngs, plan=plan)
        self.gnss_step_ns = self.gnss.step_ns
        self.truth_step_ns = round(config.truth_log.rate_s * NS_PER_S)
        th = config.chaser.thruster
        self.max_thrust_n = th.thrust_n
        self.isp_s = th.isp_s
        self.max_firing_ns = round(th.max_firing_s * NS_PER_S)
        self.dry_mass_kg = config.chaser.mass_kg - th.total_impulse_n_s / (th.isp_s * G0_M_S2)
        self.burns: list[_Burn] = []
        from sim.thruster_faults import ThrusterTruth

        self.thruster = ThrusterTruth(plan, epoch_ns, self.isp_s)
        self.reset(epoch_ns)

    # ------------------------------------------------------------------ protocol
    def reset(self, t_ns: int) -> None:
        self.now_ns = t_ns            # last granted time: messages up to it are released
        self.t_end = t_ns             # integrated up to here; self.y is the state there
        self.y = initial_states(self.config)
        self.burns = []
        self._started = False
        self._events: list = [EventMsg(t_ns, "sim", "info", event_id, text)   # issue 11: what this run injects
                              for event_id, text in (self.plan.describe() if self.plan is not None else [])]
        self._pending: list = []      # integrated, stamped after now_ns, not yet granted
        self._pending_sorted = True   # ... and in time order (see _held_until)
        self._snapshots: list[_Snapshot] = []
        self._staged: collections.deque = collections.deque()  # (snapshot, messages) of precompute_step

    def on_message(self, msg) -> None:
        self._take_staged()
        if isinstance(msg, ThrustCommandMsg):
            self._accept_or_refuse(msg)
        elif isinstance(msg, ThrustCancelMsg):
            self._cancel(msg)

    def next_wakeup_ns(self) -> int | None:
        return None  # thrust switches are internal events; nobody else needs a grant for them

    def update(self, t_ns: int) -> list:
        self._take_staged()
        out = self._events
        self._events = []
        if not self._started:
            out += self._batch_messages([self.now_ns], {n: self.y[n][None, :] for n in SPACECRAFT})  # at the epoch
            self._started = True
        while self.t_end < t_ns:
            self._integrate_segment()
        unsorted = bool(out)   # events (and the epoch's samples) go before or among the held ones
        due = self._held_until(t_ns)
        out += due
        if self._pending_sorted:
            del self._pending[:len(due)]
        else:
            self._pending = [m for m in self._pending if m.t_ns > t_ns]
        self.now_ns = max(self.now_ns, t_ns)
        self._snapshots = [sn for k, sn in enumerate(self._snapshots)
                           if k + 1 == len(self._snapshots) or self._snapshots[k + 1].t_ns > self.now_ns]
        if unsorted or not self._pending_sorted:   # (held ones in time order: the sort would keep them so)
            out.sort(key=lambda m: m.t_ns)  # stable: same-time messages keep their construction order
        return out

    def _held_until(self, t_ns: int) -> list:
        """The held messages stamped at or before ``t_ns``, in held order (state unchanged).

        The held messages are in time order (a segment's messages are, and each segment starts
        where the one before ended; :meth:`_keep_pending` checks it as they come), so these are
        the first ones, found by bisection rather than a scan of the hours held ahead on every
        grant. Were they ever not in order, a scan."""
        if self._pending_sorted:
            return self._pending[:bisect.bisect_right(self._pending, t_ns, key=_stamp)]
        return [m for m in self._pending if m.t_ns <= t_ns]

    def preview(self, t_ns: int) -> list | None:
        """What :meth:`update` ``(t_ns)`` would return if nothing arrives before it, without
        releasing anything, or None when that takes more than held messages (events to send,
        the first grant, a truth not yet integrated past ``t_ns``). Previews change no state
        but the taking-in of finished work-ahead steps (what every call does), so the messages
        of the run are the same with them (the time protocol's provisional grants,
        :mod:`tools.runtime.node`). The list is the one ``update(t_ns)`` then returns, element
        for element (the same objects)."""
        self._take_staged()
        if self._events or not self._started or self.t_end <= t_ns or t_ns < self.now_ns:
            return None
        out = self._held_until(t_ns)
        if not self._pending_sorted:
            out.sort(key=lambda m: m.t_ns)
        return out

    def precompute(self, limit_ns: int) -> None:
        """Integrate ahead (at most to ``limit_ns``) so that a full segment lies beyond now."""
        self._take_staged()
        while self.t_end < self.ahead_target_ns(limit_ns):
            self._integrate_segment()

    # ------------------------------------------------------------------ work-ahead in steps
    # For a runner that integrates ahead on another thread across grants (the in-process run
    # and the zenoh simulator process, tools/runtime/work_ahead.py). ``precompute(limit)`` called now equals
    # ``precompute_step(ahead_target_ns(limit))`` repeated until it returns None; the steps'
    # segments are held apart until the next ``update``/``on_message``/``precompute`` takes them
    # in, so what they release is the same. While a step runs on another thread, the caller
    # may only call ``next_wakeup_ns()`` and ``update(t)`` with ``t < integrated_ns()`` as it
    # was after the last finished step (every segment holding a message up to ``t``, one
    # starting at ``t`` included, is integrated: update integrates nothing and touches no
    # state a step writes); everything else waits for the steps.

    def ahead_target_ns(self, limit_ns: int) -> int:
        """Where ``precompute(limit_ns)`` called now integrates to: :attr:`work_ahead_ns` beyond now."""
        return min(limit_ns, self.now_ns + self.work_ahead_ns)

    def integrated_ns(self) -> int:
        """The truth is integrated up to here (UTC ns; the end of the last segment)."""
        return self.t_end

    def precompute_step(self, target_ns: int) -> int | None:
        """Integrate the next segment if the truth ends before ``target_ns``, held apart
        until taken in; the new :meth:`integrated_ns`, or None when nothing was due."""
        if self.t_end >= target_ns:
            return None
        self._integrate_segment(staged=True)
        return self.t_end

    def _take_staged(self) -> None:
        """Take in the segments of finished steps, in order: their rollback points and their
        messages stamped after now. Under the contract above now is the one the synchronous
        ``precompute`` had (a segment taken in after an ``update(t)`` starts after ``t``)."""
        while self._staged:
            sn, msgs = self._staged.popleft()
            self._snapshots.append(sn)
            self._keep_pending(msgs)

    # ------------------------------------------------------------------ thrust
    def _propellant_kg(self) -> float:
        return self.y["chaser"][6] - self.dry_mass_kg

    def _refuse(self, cmd: ThrustCommandMsg, reason: str) -> None:
        t = max(cmd.t_ns, self.now_ns)
        self._events.append(ThrusterEventMsg(t, cmd.burn_id, "refused", reason, 0.0, self._propellant_kg(),
                                             float(self.y["chaser"][6])))
        self._events.append(EventMsg(t, "sim", "warning", "thrust_refused", f"burn {cmd.burn_id}: {reason}"))

    def _accept_or_refuse(self, cmd: ThrustCommandMsg) -> None:
        if cmd.axis not in AXES or cmd.sign not in (-1, 1):
            return self._refuse(cmd, f"invalid axis/sign {cmd.sign:+d}{cmd.axis}")
        if not (0.0 < cmd.thrust_n <= self.max_thrust_n * (1 + 1e-12)):
            return self._refuse(cmd, f"thrust {cmd.thrust_n} N outside (0, {self.max_thrust_n}] N")
        if cmd.start_ns < self.now_ns:
            return self._refuse(cmd, f"start {cmd.start_ns} is in the past (now {self.now_ns})")
        if cmd.stop_ns <= cmd.start_ns:
            return self._refuse(cmd, "stop is not after start")
        if cmd.stop_ns - cmd.start_ns > self.max_firing_ns:
            return self._refuse(cmd, f"firing of {(cmd.stop_ns - cmd.start_ns) / 1e9:.1f} s exceeds the thruster limit")
        for b in self.burns:
            if cmd.start_ns < b.cmd.stop_ns and b.cmd.start_ns < cmd.stop_ns:
                return self._refuse(cmd, f"overlaps burn {b.cmd.burn_id}")
        need_kg = cmd.thrust_n * (cmd.stop_ns - cmd.start_ns) / NS_PER_S / (self.isp_s * G0_M_S2)
        committed = sum(b.cmd.thrust_n * (b.cmd.stop_ns - b.cmd.start_ns) / NS_PER_S / (self.isp_s * G0_M_S2)
                        for b in self.burns)
        if need_kg + committed > self._propellant_kg():
            return self._refuse(cmd, f"not enough propellant ({self._propellant_kg():.4f} kg left)")
        if cmd.start_ns < self.t_end:
            self._roll_back(cmd.start_ns)
        ex = self.thruster.execute(cmd)
        true_cmd = cmd if ex.notes == () and ex.thrust_n == cmd.thrust_n else dataclasses.replace(
            cmd, thrust_n=ex.thrust_n, stop_ns=ex.stop_ns)
        reported = (cmd.thrust_n * (cmd.stop_ns - cmd.start_ns) / NS_PER_S / float(self.y["chaser"][6])
                    if ex.report_commanded else None)     # F / m T: what a thruster that believes it fired says
        self.burns.append(_Burn(true_cmd, isp_s=ex.isp_s, direction_rsw=ex.direction_rsw, reported_dv_m_s=reported))
        self.burns.sort(key=lambda b: b.cmd.start_ns)
        t = max(cmd.t_ns, self.now_ns)
        self._events.append(ThrusterEventMsg(t, cmd.burn_id, "accepted", "", 0.0,
                                             self._propellant_kg(), float(self.y["chaser"][6])))
        self._events += [EventMsg(t, "sim", "warning", "fault_injected", f"burn {cmd.burn_id}: {note}")
                         for note in ex.notes]

    def _cancel(self, msg: ThrustCancelMsg) -> None:
        """Withdraw an accepted firing that has not started: no thrust, a 'cancelled' event.

        The truth may have integrated past the firing's start already (work-ahead): it rolls
        back to the segment before the start's break and integrates again without the firing
        (the same segments, so the same bits, as a run that never had the command). A firing already started (its start at or before the last granted
        time) or unknown is not touched: a warning event says so.
        """
        t = max(msg.t_ns, self.now_ns)
        # a firing integrated past its stop is only in the rollback points
        cmds = [b.cmd for b in self.burns] + [b.cmd for sn in reversed(self._snapshots) for b in sn.burns]
        cmd = next((c for c in cmds if c.burn_id == msg.burn_id), None)
        if cmd is None or cmd.start_ns <= t:
            why = "unknown or already flown" if cmd is None else "already started"
            self._events.append(EventMsg(t, "sim", "warning", "thrust_cancel_ignored",
                                         f"burn {msg.burn_id}: cancel ({msg.reason}) ignored, {why}"))
            return
        if cmd.start_ns < self.t_end:
            # back to before the segment break its start made: the segments (and the bits) of a
            # run that never had the command
            self._roll_back(cmd.start_ns - 1)
        self.burns = [b for b in self.burns if b.cmd.burn_id != msg.burn_id]
        # its 'started' is stamped at the rollback point itself (kept by the rollback): not sent
        dropped = [m for m in self._pending if isinstance(m, (ThrusterEventMsg, TruthFiringMsg)) and m.burn_id == msg.burn_id]
        if self.prepare_bodies:
            codec.forget(dropped)
        self._pending = [m for m in self._pending
                         if not (isinstance(m, (ThrusterEventMsg, TruthFiringMsg)) and m.burn_id == msg.burn_id)]
        self._events.append(ThrusterEventMsg(t, msg.burn_id, "cancelled", msg.reason, 0.0, self._propellant_kg(),
                                             float(self.y["chaser"][6])))

    # ------------------------------------------------------------------ propagation
    def _grid(self, t0: int, t1: int, step: int) -> list[int]:
        """Sample times of a grid of ``step`` from the epoch in (t0, t1]."""
        k0 = (t0 - self.epoch_ns) // step + 1
        k1 = (t1 - self.epoch_ns) // step
        return [self.epoch_ns + k * step for k in range(k0, k1 + 1)]

    def _next_break(self, t0: int) -> int:
        """End of the segment starting at t0: the next hour boundary or thrust switch."""
        nxt = self.epoch_ns + ((t0 - self.epoch_ns) // SEGMENT_NS + 1) * SEGMENT_NS
        for b in self.burns:
            for sw in (b.cmd.start_ns, b.cmd.stop_ns):
                if t0 < sw < nxt:
                    nxt = sw
        return nxt

    def _integrate_segment(self, staged: bool = False) -> None:
        t0 = self.t_end
        sn = _Snapshot(t0, {n: self.y[n].copy() for n in SPACECRAFT}, tuple(dataclasses.replace(b) for b in self.burns),
                       self.gnss.rng_states())
        t1 = self._next_break(t0)
        msgs = self._segment(t0, t1)
        if self.prepare_bodies:
            codec.prepare(msgs)
        self.t_end = t1
        if staged:   # precompute_step: taken in by the caller's next call (_take_staged)
            self._staged.append((sn, msgs))
            return
        self._snapshots.append(sn)
        self._keep_pending(msgs)

    def _keep_pending(self, msgs: list) -> None:
        """Hold a segment's messages stamped after now (a re-integration never repeats one)."""
        now = self.now_ns
        new = [m for m in msgs if m.t_ns > now]
        if new and self._pending_sorted:
            last = self._pending[-1].t_ns if self._pending else new[0].t_ns
            self._pending_sorted = last <= new[0].t_ns and all(a.t_ns <= b.t_ns for a, b in zip(new, new[1:]))
        self._pending += new
        if self.prepare_bodies:
            codec.forget([m for m in msgs if m.t_ns <= now])

    def _roll_back(self, t_ns: int) -> None:
        """Forget what was integrated after the segment start at or before ``t_ns``."""
        k = max(i for i, sn in enumerate(self._snapshots) if sn.t_ns <= t_ns)
        sn = self._snapshots[k]
        del self._snapshots[k:]
        self.t_end = sn.t_ns
        self.y = {n: v.copy() for n, v in sn.y.items()}
        self.burns = [dataclasses.replace(b) for b in sn.burns]
        self.gnss.restore_rng_states(sn.rng_states)
        if self.prepare_bodies:
            codec.forget([m for m in self._pending if m.t_ns > sn.t_ns])
        self._pending = [m for m in self._pending if m.t_ns <= sn.t_ns]

    def _active_burn(self, t0: int, t1: int) -> _Burn | None:
        for b in self.burns:
            if b.cmd.start_ns <= t0 and t1 <= b.cmd.stop_ns:
                return b
        return None

    def _segment(self, t0: int, t1: int) -> list:
        e = self.epoch_ns
        s0, s1 = (t0 - e) / NS_PER_S, (t1 - e) / NS_PER_S
        times = sorted(set(self._grid(t0, t1, self.gnss_step_ns)) | set(self._grid(t0, t1, self.truth_step_ns)))
        ts = np.array([(t - e) / NS_PER_S for t in times])
        out = []
        burn = self._active_burn(t0, t1)
        if burn is not None and burn.cmd.start_ns == t0:
            burn.mass_start_kg = float(self.y["chaser"][6])
        samples = {}
        jobs = []
        for name in SPACECRAFT:
            thrust = None
            if name == "chaser" and burn is not None:
                c = burn.cmd
                thrust = ThrustSpec(axis=AXES[c.axis], sign=c.sign, thrust_n=c.thrust_n, isp_s=burn.isp_s or self.isp_s,
                                    direction_rsw=burn.direction_rsw)
            # attitude_drag: the thrust-pointing areas over an executing firing (constant per segment)
            prop = self.prop.get("chaser_firing", self.prop[name]) if thrust is not None else self.prop[name]
            jobs.append((prop, s0, self.y[name], s1, ts if len(ts) else None, thrust))
        # both spacecraft in one compiled call: the results of propagating each in turn
        for name, (y1, ys) in zip(SPACECRAFT, propagate_together(jobs)):
            if name == "chaser" and burn is not None:
                burn.dv_m_s += (burn.isp_s or self.isp_s) * G0_M_S2 * math.log(self.y[name][6] / y1[6])
            self.y[name] = np.asarray(y1, float)
            samples[name] = ys
        if burn is not None and not burn.started and burn.cmd.start_ns == t0:
            burn.started = True
            out.append(ThrusterEventMsg(t0, burn.cmd.burn_id, "started", "", 0.0, self._propellant_kg(),
                                        float(self.y["chaser"][6])))
        out += self._batch_messages(times, samples)
        if burn is not None and burn.cmd.stop_ns == t1:
            dv = burn.dv_m_s if burn.reported_dv_m_s is None else burn.reported_dv_m_s
            out.append(ThrusterEventMsg(t1, burn.cmd.burn_id, "stopped", "", dv, self._propellant_kg(),
                                        float(self.y["chaser"][6])))
            out.append(self._firing_record(burn))
            self.burns.remove(burn)
        # a burn that starts exactly at t1 starts in the next segment; one that started at t0 is marked there
        return out

    def _firing_record(self, burn: _Burn) -> TruthFiringMsg:
        """The truth record of a firing at its stop: what was flown and delivered (module
        ``interfaces.messages.state``); built where the 'stopped' event is, so a rollback or a
        re-integration treats both alike (one record per executed firing, same order)."""
        c = burn.cmd
        if burn.direction_rsw is not None:
            d = tuple(float(x) for x in burn.direction_rsw)
        else:
            e = [0.0, 0.0, 0.0]
            e[AXES[c.axis]] = float(c.sign)
            d = tuple(e)
        return TruthFiringMsg(c.stop_ns, c.burn_id, c.start_ns, c.stop_ns, float(c.thrust_n),
                              float(burn.isp_s or self.isp_s), d, float(burn.dv_m_s), burn.mass_start_kg,
                              float(self.y["chaser"][6]))

    def _batch_messages(self, times: list[int], ys: dict) -> list:
        """GNSS fixes, illumination, truth and relative states at sample times (vectorised per batch).

        ``ys[name]`` has shape (len(times), 7). GNSS noise: :class:`sim.sensors.gnss.GnssReceivers`
        (one draw per spacecraft and batch, target first).
        """
        if not times:
            return []
        e = self.epoch_ns
        tt = np.asarray(times, dtype=np.int64)
        gnss = (tt - e) % self.gnss_step_ns == 0
        truth = (tt - e) % self.truth_step_ns == 0
        rows: list[list] = [[] for _ in times]
        gidx = np.flatnonzero(gnss)
        if gidx.size:
            gtimes = [times[k] for k in gidx]
            gl = gidx.tolist()
            for name in SPACECRAFT:
                for j, fix in self.gnss.measure(name, gtimes, ys[name][gidx]):
                    rows[gl[j]].append(fix)
            yc = ys["chaser"][gidx]
            m = rsw_matrix(yc[:, :3], yc[:, 3:6])
            lit, sun = self.prop["chaser"].illumination_batch(np.array([(times[k] - e) / NS_PER_S for k in gidx]),
                                                              yc[:, :3])
            sun_rsw = _rows_mv(m, sun).tolist()
            lit = lit.tolist()
            sun = sun.tolist()
            for j, k in enumerate(gidx.tolist()):
                rows[k].append(IlluminationMsg(times[k], lit[j], tuple(sun[j]), tuple(sun_rsw[j])))
        tidx = np.flatnonzero(truth)
        if tidx.size:
            yt = {name: ys[name][tidx].tolist() for name in SPACECRAFT}
            rel = relative_states(ys["target"][tidx], ys["chaser"][tidx])
            for j, k in enumerate(tidx.tolist()):
                for name in SPACECRAFT:
                    y = yt[name][j]
                    rows[k].append(TruthStateMsg(times[k], name, tuple(y[:3]), tuple(y[3:6]), y[6]))
                rel_r, rel_v, rng = rel[0][j], rel[1][j], rel[2][j]
                rows[k].append(RelativeStateMsg(times[k], tuple(rel_r), tuple(rel_v), rng))
        return [msg for row in rows for msg in row]


def _stamp(msg) -> int:
    return msg.t_ns


def _rows_mv(m: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Row-wise ``m[k] @ x[k]`` for m (n, 3, 3), x (n, 3). A stacked matmul: numpy runs the same
    BLAS product per row as ``m[k] @ x[k]``, so the result is bit for bit the per-row one."""
    return np.matmul(m, x[:, :, None])[:, :, 0]


def _rows_dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise ``np.dot(a[k], b[k])`` (n, 3) -> (n,), bit for bit (same BLAS dot per row)."""
    return np.matmul(a[:, None, :], b[:, :, None])[:, 0, 0]


def relative_states(y_target: np.ndarray, y_chaser: np.ndarray) -> tuple[list, list, list]:
    """:func:`relative_state` for (n, >= 6) state rows at once: lists of rel_r, rel_v (RSW) and
    ranges, bit for bit the per-row values."""
    r1, v1 = y_target[:, :3], y_target[:, 3:6]
    m = rsw_matrix(r1, v1)
    dr = y_chaser[:, :3] - r1
    dv = y_chaser[:, 3:6] - v1
    w = _rows_cross(r1, v1) / _rows_dot(r1, r1)[:, None]
    rel_v = _rows_mv(m, dv - _rows_cross(w, dr))
    rel_r = _rows_mv(m, dr)
    rng = np.sqrt(_rows_dot(dr, dr))  # = np.linalg.norm(dr[k]) per row, bit for bit
    return rel_r.tolist(), rel_v.tolist(), rng.tolist()


def relative_state(t_ns: int, y_target: np.ndarray, y_chaser: np.ndarray) -> RelativeStateMsg:
    """Chaser relative to target in the target's RSW frame (position, and velocity seen in that rotating frame)."""
    r1, v1 = y_target[:3], y_target[3:6]
    m = rsw_matrix(r1, v1)
    dr = y_chaser[:3] - r1
    dv = y_chaser[3:6] - v1
    w = np.cross(r1, v1) / np.dot(r1, r1)  # frame angular velocity (rad/s), GCRF
    rel_v = m @ (dv - np.cross(w, dr))
    rel_r = m @ dr
    return RelativeStateMsg(t_ns, tuple(float(x) for x in rel_r), tuple(float(x) for x in rel_v),
                            float(np.linalg.norm(dr)))
