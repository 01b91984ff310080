"""Onboard battery model: state of charge from illumination, bus load and thruster use.

Power balance (W), integrated exactly over piecewise-constant intervals:
``P = P_solar * f_sun - P_bus - (P_thruster if firing)`` with ``P_solar`` the wings' output
when sun-pointing (charging attitude) or off-pointing (firing attitude, the body-fixed
thruster points along the velocity), ``f_sun`` the sunlit fraction from the simulator's
IlluminationMsg (0 in umbra), held constant until the next sample. Charge is clamped to
[0, capacity]. Paper: 45 Wh battery, two body-fixed wings, 20 W resistojet.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class BatteryParams:
    capacity_wh: float
    initial_soc: float
    min_soc: float
    bus_load_w: float
    solar_sun_pointing_w: float
    solar_firing_w: float
    thruster_power_w: float

    @classmethod
    def from_scenario(cls, chaser: dict) -> "BatteryParams":
        b = chaser["battery"]
        return cls(b["capacity_wh"], b["initial_soc"], b["min_soc"], b["bus_load_w"],
                   b["solar_power_sun_pointing_w"], b["solar_power_firing_w"], chaser["thruster"]["power_w"])

    def net_power_w(self, sunlit_fraction: float, firing: bool) -> float:
        solar = self.solar_firing_w if firing else self.solar_sun_pointing_w
        load = self.bus_load_w + (self.thruster_power_w if firing else 0.0)
        return solar * sunlit_fraction - load


class Battery:
    """State of charge, advanced in simulated time.

    ``advance(t_ns)`` integrates from the last time with the current sunlit fraction and the
    known firing intervals (``add_firing``); ``set_sunlit(t_ns, f)`` first advances, then
    changes the fraction. Before the first illumination sample the fraction is 0 (no
    charge assumed: the conservative "not yet").
    """

    def __init__(self, params: BatteryParams, t_ns: int) -> None:
        self.p = params
        self.t_ns = t_ns
        self.energy_wh = params.initial_soc * params.capacity_wh
        self.sunlit = 0.0
        self.have_sun = False
        self.firings: list[tuple[int, int]] = []
        self.min_soc_seen = params.initial_soc
        # running mean of the sunlit fraction over recent samples (for predictions)
        self._sun_hist: deque[float] = deque(maxlen=96)

    @property
    def soc(self) -> float:
        return self.energy_wh / self.p.capacity_wh

    def add_firing(self, start_ns: int, stop_ns: int) -> None:
        self.firings.append((start_ns, stop_ns))

    def _firing_overlap_s(self, t0: int, t1: int) -> float:
        tot = 0
        for a, b in self.firings:
            lo, hi = max(a, t0), min(b, t1)
            if hi > lo:
                tot += hi - lo
        return tot * 1e-9

    def advance(self, t_ns: int) -> None:
        if t_ns <= self.t_ns:
            return
        t0 = self.t_ns
        fs = self.firings
        if not fs or (len(fs) == 1 and fs[0][0] >= t_ns):
            # no firing booked, or only one that starts later (most samples): one piece in the
            # charging attitude; the same arithmetic as the general case (_advance_in_pieces)
            # (net_power_w(sunlit, False) written out), which would keep that firing booked
            p = self.p
            net_w = p.solar_sun_pointing_w * self.sunlit - (p.bus_load_w + 0.0)
            e = self.energy_wh + net_w * ((t_ns - t0) * 1e-9 / 3600.0)
            cap = p.capacity_wh
            self.energy_wh = e = cap if e > cap else (e if e > 0.0 else 0.0)
            soc = e / cap
            if soc < self.min_soc_seen:
                self.min_soc_seen = soc
            self.t_ns = t_ns
            return
        self._advance_in_pieces(t_ns)

    def _advance_in_pieces(self, t_ns: int) -> None:
        """The general case of :meth:`advance`: the sample split at the firing edges, so that
        clamping is applied per piece (each piece charging or firing)."""
        t0 = self.t_ns
        inner = [x for f in self.firings for x in f if t0 < x < t_ns]
        edges = sorted({t0, t_ns, *inner}) if inner else (t0, t_ns)
        for a, b in zip(edges[:-1], edges[1:]):
            firing = self._firing_overlap_s(a, b) > 0
            dt_h = (b - a) * 1e-9 / 3600.0
            self.energy_wh = min(self.p.capacity_wh,
                                 max(0.0, self.energy_wh + self.p.net_power_w(self.sunlit, firing) * dt_h))
            self.min_soc_seen = min(self.min_soc_seen, self.soc)
        self.t_ns = t_ns
        if self.firings:
            self.firings = [f for f in self.firings if f[1] > t_ns]

    def set_sunlit(self, t_ns: int, fraction: float) -> None:
        self.advance(t_ns)
        self.sunlit = min(1.0, max(0.0, fraction))
        self.have_sun = True
        self._sun_hist.append(self.sunlit)     # (a deque of the last 96)

    def mean_sunlit(self) -> float:
        """Mean sunlit fraction over the last ~orbit of samples (0 if none: conservative)."""
        return sum(self._sun_hist) / len(self._sun_hist) if self._sun_hist else 0.0

    def predict_soc(self, start_ns: int, duration_s: float) -> tuple[float, float]:
        """Predicted (SoC at start, SoC at end) of a firing from now.

        Charging until the start at the recent mean sunlit fraction; during the firing the
        worst case (umbra: no solar input even if off-pointing wings see some sun).
        """
        e = self.energy_wh
        coast_h = max(0.0, (start_ns - self.t_ns) * 1e-9 / 3600.0)
        e = min(self.p.capacity_wh, max(0.0, e + self.p.net_power_w(self.mean_sunlit(), False) * coast_h))
        start = e / self.p.capacity_wh
        e_end = e + self.p.net_power_w(0.0, True) * duration_s / 3600.0
        return start, e_end / self.p.capacity_wh
