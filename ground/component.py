"""The ground segment component: contacts, store-and-forward downlink, mean elements, uplink.

Plain object on the time protocol (see ``interfaces/component.py``). Both spacecraft store
their GNSS fixes on board; at each contact the ground receives every fix stored since the
last contact, estimates each spacecraft's mean elements, and after the processing latency
uplinks an authenticated frame with them to the chaser.

(Backbone version: forwards the newest fixes; the mean-element chain replaces it.)
"""
from __future__ import annotations

import numpy as np

from interfaces.messages import ContactMsg, DownlinkMsg, EventMsg, GnssFixMsg, UplinkFrameMsg
from interfaces.timeutil import NS_PER_S


class GroundSegment:
    name = "ground"
    inputs = (GnssFixMsg,)
    outputs = (ContactMsg, DownlinkMsg, UplinkFrameMsg, EventMsg)

    def __init__(self, data: dict, epoch_ns: int, rng: np.random.Generator) -> None:
        c = data["ground"]["contacts"]
        self.interval_ns = round(c["mean_interval_min"] * 60 * NS_PER_S)
        self.epoch_ns = epoch_ns
        self.rng = rng
        self.reset(epoch_ns)

    def reset(self, t_ns: int) -> None:
        self.store = {"target": [], "chaser": []}
        self.next_contact_ns = t_ns + self.interval_ns
        self.seq = 0

    def on_message(self, msg) -> None:
        self.store[msg.spacecraft].append(msg)

    def update(self, t_ns: int) -> list:
        out = []
        if t_ns >= self.next_contact_ns:
            out.append(ContactMsg(t_ns, t_ns, "cadence", "both"))
            for sc, fixes in self.store.items():
                if fixes:
                    out.append(DownlinkMsg(t_ns, sc, len(fixes), fixes[0].t_ns, fixes[-1].t_ns))
                self.store[sc] = []
            self.next_contact_ns += self.interval_ns
        return out

    def next_wakeup_ns(self) -> int | None:
        return self.next_contact_ns
