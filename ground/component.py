"""The ground segment component: contacts, store-and-forward downlink, mean elements, uplink.

Plain object on the time protocol (see ``interfaces/component.py``). Both spacecraft store
their GNSS fixes on board (the simulator's fix messages are the receivers' output; the
ground treats them as the onboard store). At each contact the ground receives every fix
stored since the previous contact, estimates each spacecraft's Eckstein-Hechler mean
elements at the contact time by least squares over those fixes (``ground.estimation``),
and after the processing latency uplinks one authenticated frame with both to the chaser
(``ground.uplink``).

Contacts: ``cadence`` mode draws the gap to the next contact as mean ± uniform jitter
from the component's own seeded generator (the paper's ~175-minute average update).
"""
from __future__ import annotations

import numpy as np

from ground.estimation import estimate_mean_elements
from ground.mean_elements import THEORY_NAME
from ground.uplink import UplinkBuilder
from interfaces.keys import load_uplink_key
from interfaces.messages import (ContactMsg, DownlinkMsg, EventMsg, GnssFixMsg, MeanElementsEstimateMsg,
                                 UplinkFrameMsg)
from interfaces.timeutil import NS_PER_S

SPACECRAFT = ("target", "chaser")
MIN_FIXES = 10
THEORY_ID = "eckstein-hechler-j2j6"


class CadenceContacts:
    """Contact start times: mean interval ± uniform jitter, from a seeded generator."""

    def __init__(self, mean_ns: int, jitter_ns: int, rng: np.random.Generator) -> None:
        if jitter_ns >= mean_ns:
            raise ValueError("ground.contacts.jitter_min must be smaller than mean_interval_min")
        self.mean_ns, self.jitter_ns, self.rng = mean_ns, jitter_ns, rng

    def next_after(self, t_ns: int) -> int:
        jitter = self.rng.uniform(-self.jitter_ns, self.jitter_ns) if self.jitter_ns else 0.0
        return t_ns + self.mean_ns + int(round(jitter))


class GroundSegment:
    name = "ground"
    inputs = (GnssFixMsg,)
    outputs = (ContactMsg, DownlinkMsg, MeanElementsEstimateMsg, UplinkFrameMsg, EventMsg)

    def __init__(self, data: dict, epoch_ns: int, rng: np.random.Generator, key: bytes | None = None) -> None:
        g = data["ground"]
        c = g["contacts"]
        if c["mode"] != "cadence":
            raise NotImplementedError("ground.contacts.mode 'stations' is not wired into the ground component yet")
        self.epoch_ns = epoch_ns
        self.contacts = CadenceContacts(round(c["mean_interval_min"] * 60 * NS_PER_S),
                                        round(c.get("jitter_min", 0.0) * 60 * NS_PER_S), rng)
        self.duration_ns = round(c["duration_min"] * 60 * NS_PER_S)
        self.latency_ns = round(g["processing_latency_s"] * NS_PER_S)
        up = g["uplink"]
        if key is None:
            key = load_uplink_key(env_var=up["key_env"], key_file=up.get("key_file"))
        self.builder = UplinkBuilder(key, up["key_id"])
        self.reset(epoch_ns)

    def reset(self, t_ns: int) -> None:
        self.store: dict[str, list[GnssFixMsg]] = {s: [] for s in SPACECRAFT}
        self.next_contact_ns = self.contacts.next_after(t_ns)
        self.pending_uplink: tuple[int, dict] | None = None
        self.latest: dict[str, object] = {}

    def on_message(self, msg) -> None:
        self.store[msg.spacecraft].append(msg)

    def _estimate(self, t_ns: int, sc: str, fixes: list[GnssFixMsg], out: list) -> None:
        if len(fixes) < MIN_FIXES:
            out.append(EventMsg(t_ns, "ground", "warning", "too_few_fixes",
                                f"{sc}: {len(fixes)} fixes since the last contact (< {MIN_FIXES}); no estimate"))
            return
        e = self.epoch_ns
        t_s = np.array([(f.t_ns - e) / NS_PER_S for f in fixes])
        r = np.array([f.r_gcrf_m for f in fixes])
        v = np.array([f.v_gcrf_m_s for f in fixes])
        try:
            est = estimate_mean_elements(t_s, r, v, epoch_t_s=(t_ns - e) / NS_PER_S)
        except ValueError as exc:
            out.append(EventMsg(t_ns, "ground", "warning", "estimate_failed", f"{sc}: {exc}"))
            return
        d = est.to_dict()
        s = est.sigma
        sig = tuple(float(s[k]) for k in ("a_m", "ex", "ey", "i_rad", "raan_rad", "alpha_rad"))
        out.append(MeanElementsEstimateMsg(
            t_ns=t_ns, spacecraft=sc, theory=THEORY_ID, epoch_ns=t_ns, a_m=d["a_m"], ex=d["ex"], ey=d["ey"],
            i_rad=d["i_rad"], raan_rad=d["raan_rad"], u_rad=d["u_rad"], sigma=sig, n_fixes=len(fixes),
            residual_a_rms_m=float(est.residual_rms["a_m"])))
        self.latest[sc] = est

    def update(self, t_ns: int) -> list:
        out: list = []
        if t_ns >= self.next_contact_ns:
            t_c = self.next_contact_ns
            out.append(ContactMsg(t_c, t_c + self.duration_ns, "cadence", "both"))
            got = {}
            for sc in SPACECRAFT:
                fixes = [f for f in self.store[sc] if f.t_ns <= t_c]
                self.store[sc] = [f for f in self.store[sc] if f.t_ns > t_c]
                if fixes:
                    out.append(DownlinkMsg(t_c, sc, len(fixes), fixes[0].t_ns, fixes[-1].t_ns))
                self.latest.pop(sc, None)
                self._estimate(t_c, sc, fixes, out)
                got[sc] = sc in self.latest
            if all(got.values()):
                self.pending_uplink = (t_c + self.latency_ns, {sc: self.latest[sc] for sc in SPACECRAFT})
            else:
                out.append(EventMsg(t_c, "ground", "warning", "uplink_skipped",
                                    "no uplink this contact: " + ", ".join(s for s, ok in got.items() if not ok)
                                    + " has no estimate"))
            self.next_contact_ns = self.contacts.next_after(t_c)
        if self.pending_uplink is not None and t_ns >= self.pending_uplink[0]:
            t_u, ests = self.pending_uplink
            seq, frame = self.builder.build(t_u, ests["target"], ests["chaser"])
            out.append(UplinkFrameMsg(t_u, seq, frame.hex()))
            self.pending_uplink = None
        out.sort(key=lambda m: m.t_ns)
        return out

    def next_wakeup_ns(self) -> int | None:
        times = [self.next_contact_ns]
        if self.pending_uplink is not None:
            times.append(self.pending_uplink[0])
        return min(times)

