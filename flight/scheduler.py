"""Firing scheduler: the paper's firing rules, checked before any command leaves.

Rules (AAS 23-296, "EP-Gemini Problem Formulation" and "Maneuver Blocks"):
1. one axis of the chaser's RSW frame per firing (R, S or W, sign +1/-1);
2. each firing lasts at most ``max_firing_s`` (15 minutes);
3. at least ``charging_orbits`` full orbits of charging between the end of one firing and
   the start of the next;
4. the battery model predicts the firing ends above the minimum state of charge.
Plus sanity rules: a firing starts no earlier than now, lasts at least 1 s, and only one
firing is pending at a time. A request that breaks a rule is refused with the rule's id
and never sent.
"""
from __future__ import annotations

from dataclasses import dataclass

from flight.battery import Battery


@dataclass(frozen=True, slots=True)
class BurnRequest:
    """A firing a maneuver block asks for."""

    block: str
    axis: str
    sign: int
    start_ns: int
    duration_s: int
    note: str = ""

    @property
    def stop_ns(self) -> int:
        return self.start_ns + self.duration_s * 1_000_000_000


@dataclass(frozen=True, slots=True)
class Verdict:
    ok: bool
    rule: str      # "ok" or the id of the broken rule
    text: str


class FiringScheduler:
    """Checks burn requests against the rules and remembers the firings it let through."""

    def __init__(self, max_firing_s: float, charging_orbits: float, min_soc: float, soc_margin: float = 0.02):
        self.max_firing_s = max_firing_s
        self.charging_orbits = charging_orbits
        self.min_soc = min_soc
        self.soc_margin = soc_margin
        self.last_stop_ns: int | None = None
        self.pending: BurnRequest | None = None
        self.refusals = 0

    def earliest_start_ns(self, now_ns: int, period_s: float) -> int:
        """Earliest time a new firing may start under the charging rule."""
        t = now_ns
        ends = [x for x in (self.last_stop_ns, self.pending.stop_ns if self.pending else None) if x is not None]
        if ends:
            t = max(t, max(ends) + int(round(self.charging_orbits * period_s * 1e9)))
        return t

    def check(self, req: BurnRequest, now_ns: int, period_s: float, battery: Battery) -> Verdict:
        if req.axis not in ("R", "S", "W") or req.sign not in (1, -1):
            return self._no("axis", f"axis {req.axis!r} sign {req.sign}: one of +-R, +-S, +-W per firing")
        if req.duration_s > self.max_firing_s:
            return self._no("max_firing", f"{req.duration_s} s exceeds the {self.max_firing_s:.0f} s firing limit")
        if req.duration_s < 1:
            return self._no("min_firing", f"{req.duration_s} s: firings are commanded in whole seconds >= 1")
        if req.start_ns < now_ns:
            return self._no("in_past", "start time already passed")
        if self.pending is not None and self.pending.stop_ns > now_ns:
            return self._no("pending", f"burn {self.pending.block} still pending")
        earliest = self.earliest_start_ns(now_ns, period_s)
        if req.start_ns < earliest:
            gap_s = (req.start_ns - (earliest - int(round(self.charging_orbits * period_s * 1e9)))) * 1e-9
            return self._no("charging_gap", f"only {gap_s:.0f} s of charging after the previous firing, "
                                            f"{self.charging_orbits * period_s:.0f} s required")
        soc_start, soc_end = battery.predict_soc(req.start_ns, req.duration_s)
        if soc_end < self.min_soc + self.soc_margin:
            return self._no("battery", f"predicted SoC {soc_start:.3f} -> {soc_end:.3f} below minimum "
                                       f"{self.min_soc:.3f} (+{self.soc_margin:.2f} margin)")
        return Verdict(True, "ok", f"SoC {soc_start:.3f} -> {soc_end:.3f}")

    def commit(self, req: BurnRequest) -> None:
        """Record a firing that was checked and sent."""
        self.pending = req

    def firing_done(self, stop_ns: int) -> None:
        self.last_stop_ns = stop_ns if self.last_stop_ns is None else max(self.last_stop_ns, stop_ns)
        # ">= start": a firing cut short by the thruster (issue 11) ends before its commanded
        # stop, and only one firing is ever pending
        if self.pending is not None and self.pending.start_ns <= stop_ns:
            self.pending = None

    def _no(self, rule: str, text: str) -> Verdict:
        self.refusals += 1
        return Verdict(False, rule, text)
