"""The ground segment component: contacts, store-and-forward downlink, mean elements, uplink.

Plain object on the time protocol (see ``interfaces/component.py``). Both spacecraft store
their GNSS fixes on board (the simulator's fix messages are the receivers' output; the
ground treats them as the onboard store). At each contact the ground receives every fix
stored since the previous contact, estimates each spacecraft's Eckstein-Hechler mean
elements at the contact time by least squares over those fixes (``ground.estimation``),
and after the processing latency uplinks one authenticated frame with both to the chaser
(``ground.uplink``).

Contacts (scenario ``ground.contacts.mode``):

* ``cadence``: contacts on a regular grid of the mean interval (the paper's ~175-minute
  average update), each shifted by a uniform jitter from the component's own seeded
  generator (``ground.contacts.cadence_contacts``); both spacecraft downlink at each.
  With the dispersion ``per_contact: {ground.contact_start_sigma_s: S}`` (issue 11: contact
  time jitter, a station scheduling / pass-prediction error) contact k is moved by a further
  N(0, S) clipped at 3 S, a counter draw of (run seed, k) (``shifted_contacts``). Cadence
  contacts only: station passes are geometric, their timing error is the ground's own
  pass prediction.
* ``stations``: a contact is a pass of one spacecraft over a station (above its elevation
  mask). The ground predicts passes as a real one does, from what it knows: the launch
  provider's separation state at first, then its own latest mean-element estimate,
  propagated with the Eckstein-Hechler theory (``ground.mean_elements``) and checked
  against the stations' masks (``ground.contacts.station_contacts``). At a pass the
  spacecraft downlinks its stored fixes; an uplink goes up in a pass of the chaser once
  processing is done (the first chaser pass that is still open ``processing_latency_s``
  after its start, or the start of the next one).

Uplink faults (``uplink_errors``): a frame dropped, duplicated, bit-flipped, or delayed (held
and sent ``d`` later, stamped then: the flight verifier judges its age and sequence number).
"""
from __future__ import annotations

import dataclasses
from itertools import chain

import numpy as np

from ground import mean_elements as me
from ground.contacts import GroundStation, cadence_contacts, station_contacts
from ground.ports import GroundPorts
from ground.estimation import estimate_mean_elements
from ground.uplink import UplinkBuilder
from interfaces.deployment import deployment_states
from interfaces.scenario_config import MissionConfig
from interfaces.messages import (ContactMsg, DownlinkMsg, EventMsg, GnssFixMsg, MeanElementsEstimateMsg,
                                 UplinkFrameMsg)
from interfaces.timeutil import NS_PER_DAY, NS_PER_S

SPACECRAFT = ("target", "chaser")
MIN_FIXES = 10
THEORY_ID = "eckstein-hechler-j2j6"
NO_CONTACT_NS = 2**62  # after the last scheduled contact


def shifted_contacts(contacts: list, shift_ns, start_ns: int, end_ns: int) -> list:
    """Cadence contacts with contact k moved by ``shift_ns(k)`` (start and end; the issue-11
    contact time jitter), kept in ``(start_ns, end_ns]`` and never before the previous one's
    end (a station does one pass at a time). Indices are of the unshifted schedule."""
    out = []
    for k, c in enumerate(contacts):
        s = c.start_ns + shift_ns(k)
        if out:
            s = max(s, out[-1].end_ns + 1)
        s = max(s, start_ns + 1)
        if s > end_ns:
            break
        out.append(dataclasses.replace(c, start_ns=s, end_ns=s + (c.end_ns - c.start_ns)))
    return out


class PassPredictor:
    """Predicted station passes of one spacecraft from its latest mean elements (EH theory)."""

    HORIZON_S = 86400.0
    SAMPLE_S = 30.0

    def __init__(self, stations: list[GroundStation], epoch_ns: int) -> None:
        self.stations = stations
        self.epoch_ns = epoch_ns

    def passes(self, mean: me.MeanElements, mean_t_ns: int, from_ns: int) -> list:
        """Passes starting after ``from_ns`` within the horizon, predicted from ``mean`` at ``mean_t_ns``."""
        n = int(self.HORIZON_S / self.SAMPLE_S) + 1
        t = from_ns + np.arange(n, dtype=np.int64) * int(self.SAMPLE_S * NS_PER_S)
        m = me.propagate_mean(mean, (t - mean_t_ns) / NS_PER_S)
        r, _ = me.mean_to_osculating(m)
        return [c for c in station_contacts(self.stations, t, r, min_duration_s=60.0) if c.start_ns > from_ns]


def initial_mean_elements(cfg: MissionConfig) -> dict[str, me.MeanElements]:
    """What the ground knows at separation: the deployment state vectors, as mean elements."""
    out = {}
    for sc, (r, v) in deployment_states(cfg).items():
        m = me.osculating_to_mean(r[None, :], v[None, :])
        out[sc] = me.MeanElements(*(float(np.atleast_1d(x)[0]) for x in m.as_tuple()))
    return out


class GroundFaults:
    """Ground-side fault injection (issue 11): which contacts are missed, what happens to a frame.

    Draws are counter streams of (run seed, contact index / frame sequence number)
    (``interfaces.faults``), so they do not consume the contact generator's numbers.
    Each injected fault is an event (``fault_injected``).
    """

    def __init__(self, plan, epoch_ns: int) -> None:
        from interfaces import faults as F

        self.F = F
        self.plan = plan
        fp = plan.faults if plan is not None else F.FaultPlan()
        self.outages = [F.window_ns(epoch_ns, f.start_days, f.start_days + f.duration_days)
                        for f in fp.of(F.GroundOutage)]
        self.missed_faults = fp.of(F.MissedContacts)
        self.uplink_faults = fp.of(F.UplinkErrors)
        disp = plan.dispersions if plan is not None else F.Dispersions()
        self.contact_sigma_s = disp.contact_sigma("ground.contact_start_sigma_s")

    def in_outage(self, t_ns: int) -> bool:
        return any(a <= t_ns < b for a, b in self.outages)

    def missed(self, k: int, start_ns: int, out: list) -> bool:
        """Whether contact ``k`` (schedule order) starting at ``start_ns`` does not happen."""
        if self.in_outage(start_ns):
            out.append(EventMsg(start_ns, "ground", "warning", "fault_injected",
                                f"contact {k}: ground outage, no contact"))
            return True
        for f in self.missed_faults:
            if k in f.contacts or (f.probability and float(self.F.counter_uniform(
                    self.plan.seed, self.F.STREAM_CONTACT, k)) < f.probability):
                out.append(EventMsg(start_ns, "ground", "warning", "fault_injected", f"contact {k}: missed"))
                return True
        return False

    def uplink(self, t_ns: int, seq: int, frame: bytes, out: list) -> list[tuple[int, bytes]]:
        """The frames that really go up for one built frame, with their times: none, one (maybe
        corrupted) or two, at ``t_ns`` or, delayed, later (``interfaces.faults.uplink_delay_s``)."""
        frames = self._frames(t_ns, seq, frame, out)
        t_up = t_ns
        for f in self.uplink_faults:
            d = self.F.uplink_delay_s(self.plan.seed, seq, f) if frames else None
            if d is not None:
                t_up = t_ns + max(1, round(d * NS_PER_S))
                out.append(EventMsg(t_ns, "ground", "warning", "fault_injected",
                                    f"uplink seq {seq}: frame delayed by {d:.1f} s"))
                break
        return [(t_up, f) for f in frames]

    def contact_shift_ns(self, k: int) -> int:
        """Start shift (ns) of cadence contact ``k`` (dispersion ``ground.contact_start_sigma_s``)."""
        return round(float(self.F.contact_shift_s(self.plan.seed, k, self.contact_sigma_s)) * NS_PER_S)

    def _frames(self, t_ns: int, seq: int, frame: bytes, out: list) -> list[bytes]:
        F = self.F
        if self.in_outage(t_ns):
            out.append(EventMsg(t_ns, "ground", "warning", "fault_injected", f"uplink seq {seq}: ground outage, not sent"))
            return []
        frames = [frame]
        for f in self.uplink_faults:
            u = [float(F.counter_uniform(self.plan.seed, F.STREAM_UPLINK * 10 + j, seq)) for j in range(3)]
            if u[0] < f.drop_probability:
                out.append(EventMsg(t_ns, "ground", "warning", "fault_injected", f"uplink seq {seq}: frame dropped"))
                return []
            if u[1] < f.bitflip_probability:
                bit = int(F.counter_uniform(self.plan.seed, F.STREAM_UPLINK_BIT, seq) * len(frame) * 8)
                b = bytearray(frames[0])
                b[bit // 8] ^= 1 << (bit % 8)
                frames = [bytes(b)]
                out.append(EventMsg(t_ns, "ground", "warning", "fault_injected", f"uplink seq {seq}: bit {bit} flipped"))
            if u[2] < f.duplicate_probability:
                frames = frames + frames[:1]
                out.append(EventMsg(t_ns, "ground", "warning", "fault_injected", f"uplink seq {seq}: frame duplicated"))
        return frames


class GroundSegment(GroundPorts):
    """The ground segment (interfaces.component.Component; its ports, granted only when due:
    ``ground/ports.py``)."""

    def __init__(self, config: MissionConfig, epoch_ns: int, rng: np.random.Generator,
                 key: bytes, plan=None) -> None:
        """``plan``: the run's faults (``interfaces.faults.RunPlan``; None: nominal): ground outages,
        missed contacts and uplink-frame errors are injected here (issue 11)."""
        g = config.ground
        self.faults = GroundFaults(plan, epoch_ns)
        c = g.contacts
        self.mode = c.mode
        self.epoch_ns = epoch_ns
        self.config = config
        self.predictor = PassPredictor([GroundStation.from_config(st) for st in c.stations], epoch_ns)
        # cadence mode: the whole schedule, drawn once (a jittered regular grid keeps the
        # long-run mean interval exact, see ground.contacts)
        end_ns = epoch_ns + round(config.scenario.duration_days * NS_PER_DAY)
        self.cadence = [] if self.mode != "cadence" else cadence_contacts(
            epoch_ns, end_ns, 60.0 * c.mean_interval_min, 60.0 * c.jitter_min, 60.0 * c.duration_min, rng)
        if self.cadence and self.faults.contact_sigma_s:
            self.cadence = shifted_contacts(self.cadence, self.faults.contact_shift_ns, epoch_ns, end_ns)
        self.latency_ns = round(g.processing_latency_s * NS_PER_S)
        up = g.uplink
        # the uplink key comes as bytes from the composition (which reads the env / key file)
        self.builder = UplinkBuilder(key, up.key_id)
        self.reset(epoch_ns)

    def reset(self, t_ns: int) -> None:
        self.store: dict[str, list[GnssFixMsg]] = {s: [] for s in SPACECRAFT}
        self.pending_uplink: tuple[int, dict] | None = None
        self.latest: dict[str, object] = {}
        self.n_fixes_rejected = {s: 0 for s in SPACECRAFT}   # outliers the estimation gate rejected
        self.estimates: dict[str, object] = {}  # newest estimate of each spacecraft (stations mode)
        self.known = {sc: (m, t_ns) for sc, m in initial_mean_elements(self.config).items()}
        self.passes: list = []  # (start_ns, end_ns, station, spacecraft), predicted, sorted
        self.last_pass_end: dict[str, int] = {}
        self.ready_uplink: dict | None = None  # estimates waiting for a chaser pass
        self.delayed: list[tuple[int, int, bytes]] = []  # (arrival, seq, frame): delayed uplink frames
        self.notes = ([EventMsg(t_ns, "ground", "warning", "dispersion_not_applied",
                                "ground.contact_start_sigma_s: cadence contacts only; station passes keep "
                                "their predicted times")] if self.mode == "stations" and self.faults.contact_sigma_s
                      else [])
        self._pass_k = 0
        if self.mode == "cadence":
            self._cadence_k = 0
            self._set_next_cadence()
        else:
            self._replan(t_ns)

    def _set_next_cadence(self) -> None:
        k = self._cadence_k
        self.next_contact_ns = self.cadence[k].start_ns if k < len(self.cadence) else NO_CONTACT_NS

    def on_message(self, msg) -> None:
        self.store[msg.spacecraft].append(msg)

    def _estimate(self, t_ns: int, sc: str, fixes: list[GnssFixMsg], out: list) -> None:
        if len(fixes) < MIN_FIXES:
            out.append(EventMsg(t_ns, "ground", "warning", "too_few_fixes",
                                f"{sc}: {len(fixes)} fixes since the last contact (< {MIN_FIXES}); no estimate"))
            return
        e = self.epoch_ns
        n = len(fixes)
        t_s = np.fromiter([(f.t_ns - e) / NS_PER_S for f in fixes], float, n)
        r = np.fromiter(chain.from_iterable([f.r_gcrf_m for f in fixes]), float, 3 * n).reshape(n, 3)
        v = np.fromiter(chain.from_iterable([f.v_gcrf_m_s for f in fixes]), float, 3 * n).reshape(n, 3)
        try:
            est = estimate_mean_elements(t_s, r, v, epoch_t_s=(t_ns - e) / NS_PER_S)
        except ValueError as exc:
            out.append(EventMsg(t_ns, "ground", "warning", "estimate_failed", f"{sc}: {exc}"))
            return
        m = est.mean  # floats, raan and alpha already in [0, 2 pi): what est.to_dict() gives
        s = est.sigma
        sig = tuple(float(s[k]) for k in ("a_m", "ex", "ey", "i_rad", "raan_rad", "alpha_rad"))
        out.append(MeanElementsEstimateMsg(
            t_ns=t_ns, spacecraft=sc, theory=THEORY_ID, epoch_ns=t_ns, a_m=m.a_m, ex=m.ex, ey=m.ey,
            i_rad=m.i_rad, raan_rad=m.raan_rad, u_rad=m.alpha_rad, sigma=sig, n_fixes=len(fixes),
            residual_a_rms_m=float(est.residual_rms["a_m"]), n_fixes_rejected=est.n_rejected))
        if est.n_rejected:
            self.n_fixes_rejected[sc] += est.n_rejected
            out.append(EventMsg(t_ns, "ground", "warning", "gnss_outliers_rejected",
                                f"{sc}: {est.n_rejected} of {len(fixes)} fixes rejected as outliers "
                                f"(total {self.n_fixes_rejected[sc]})"))
        self.latest[sc] = est

    def _replan(self, from_ns: int) -> None:
        """Predict both spacecraft's passes from the ground's latest knowledge."""
        passes = []
        for sc in SPACECRAFT:
            mean, t_mean = self.known[sc]
            done = self.last_pass_end.get(sc, -1)  # a re-predicted pass we already had is not a new one
            passes += [(c.start_ns, c.end_ns, c.station, sc) for c in self.predictor.passes(mean, t_mean, from_ns)
                       if c.start_ns > done]
        self.passes = sorted(passes)
        self.plan_until_ns = from_ns + int(PassPredictor.HORIZON_S * NS_PER_S) // 2
        self.next_contact_ns = self.passes[0][0] if self.passes else self.plan_until_ns

    def _downlink(self, t_ns: int, sc: str, out: list) -> None:
        """Contact at ``t_ns`` with spacecraft ``sc``: the fixes stored up to then come down
        (one DownlinkMsg) and are fitted (``self.latest[sc]`` holds the estimate, if any)."""
        fixes = [f for f in self.store[sc] if f.t_ns <= t_ns]
        self.store[sc] = [f for f in self.store[sc] if f.t_ns > t_ns]
        if fixes:
            out.append(DownlinkMsg(t_ns, sc, len(fixes), fixes[0].t_ns, fixes[-1].t_ns))
        self.latest.pop(sc, None)
        self._estimate(t_ns, sc, fixes, out)

    def _station_pass(self, t_ns: int, out: list) -> None:
        start, end, station, sc = self.passes.pop(0)
        self.last_pass_end[sc] = end
        self._pass_k += 1
        if self.faults.missed(self._pass_k - 1, start, out):
            if t_ns >= self.plan_until_ns or not self.passes:
                self._replan(max(t_ns, start))
            else:
                self.next_contact_ns = self.passes[0][0]
            return
        out.append(ContactMsg(start, end, station, sc))
        self._downlink(start, sc, out)
        if sc in self.latest:
            est = self.latest[sc]
            self.known[sc] = (est.mean, start)
            self.estimates[sc] = est
        if sc == "chaser" and self.ready_uplink is not None and self.pending_uplink is None:
            # processing finished before this pass: uplink at its start
            self.pending_uplink = (start, self.ready_uplink)
            self.ready_uplink = None
        if sc == "chaser" and all(s in self.estimates for s in SPACECRAFT) and sc in self.latest:
            done = start + self.latency_ns
            ests = dict(self.estimates)
            if done <= end and self.pending_uplink is None:
                self.pending_uplink = (done, ests)
            else:
                self.ready_uplink = ests
        if t_ns >= self.plan_until_ns or not self.passes or sc in self.latest:
            self._replan(max(t_ns, start))
        else:
            self.next_contact_ns = self.passes[0][0]

    def update(self, t_ns: int) -> list:
        out, self.notes = self.notes, []
        if self.mode == "stations":
            while t_ns >= self.next_contact_ns:
                if self.passes and self.passes[0][0] <= t_ns:
                    self._station_pass(t_ns, out)
                else:
                    self._replan(t_ns)
            self._send_uplink(t_ns, out)
            out.sort(key=lambda m: m.t_ns)
            return out
        if t_ns >= self.next_contact_ns and self.faults.missed(self._cadence_k, self.next_contact_ns, out):
            self._cadence_k += 1
            self._set_next_cadence()
        elif t_ns >= self.next_contact_ns:
            contact = self.cadence[self._cadence_k]
            t_c = contact.start_ns
            out.append(ContactMsg(t_c, contact.end_ns, contact.station, "both"))
            got = {}
            for sc in SPACECRAFT:
                self._downlink(t_c, sc, out)
                got[sc] = sc in self.latest
            if all(got.values()):
                self.pending_uplink = (t_c + self.latency_ns, {sc: self.latest[sc] for sc in SPACECRAFT})
            else:
                out.append(EventMsg(t_c, "ground", "warning", "uplink_skipped",
                                    "no uplink this contact: " + ", ".join(s for s, ok in got.items() if not ok)
                                    + " has no estimate"))
            self._cadence_k += 1
            self._set_next_cadence()
        self._send_uplink(t_ns, out)
        out.sort(key=lambda m: m.t_ns)
        return out

    def _send_uplink(self, t_ns: int, out: list) -> None:
        if self.pending_uplink is not None and t_ns >= self.pending_uplink[0]:
            t_u, ests = self.pending_uplink
            seq, frame = self.builder.build(t_u, ests["target"], ests["chaser"])
            for t_up, f in self.faults.uplink(t_u, seq, frame, out):
                if t_up == t_u:
                    out.append(UplinkFrameMsg(t_u, seq, f.hex()))
                else:
                    self.delayed.append((t_up, seq, f))
            self.delayed.sort(key=lambda d: (d[0], d[1]))
            self.pending_uplink = None
        while self.delayed and self.delayed[0][0] <= t_ns:
            t_up, seq, f = self.delayed.pop(0)
            out.append(UplinkFrameMsg(t_up, seq, f.hex()))

    def next_wakeup_ns(self) -> int | None:
        times = [t for t in (self.next_contact_ns, self.pending_uplink and self.pending_uplink[0],
                             self.delayed[0][0] if self.delayed else None)
                 if t is not None and t != NO_CONTACT_NS]
        return min(times) if times else None

