"""Desired relative mean elements (the paper's Delta OE_des) and the relative geometry.

Paper (AAS 23-296, "Desired Orbit Formulation"): OE_2,des = OE_1 + Delta OE_des with
Delta OE_des = (Delta a, Delta e, Delta i, Delta Omega, Delta u) = (0, 0.001, 0.02 deg, 0, 0).
Here the eccentricity target is a *vector*: the relative e-vector
``de = (ex_c - ex_t, ey_c - ey_t)`` of magnitude ``delta_e`` whose phase is set relative to
the phase of the desired relative i-vector ``di = (Delta i, sin(i) Delta Omega)``
(D'Amico & Montenbruck 2006): phase difference 0 = parallel vectors = radial and
cross-track motion never vanish together (passive safety). Differential J2 turns the
e-vector at argp_dot (~8.8 deg/day) while the i-vector stays, so a small negative bias
keeps the two nearly parallel over the first days of circumnavigation.

The Delta a target is the paper's 0 plus, optionally, the "drift-free" offset that cancels
the along-track drift J2 gives a non-zero Delta i (about -7 m for 0.02 deg here).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from flight.orbit import MeanState, secular_rates, wrap_pi


@dataclass(frozen=True, slots=True)
class Desired:
    """Desired relative mean elements (SI, rad) from the scenario's ``flight.desired``."""

    delta_a_m: float
    delta_e: float
    delta_i_rad: float
    delta_raan_rad: float
    delta_u_rad: float
    e_phase_from_i_rad: float
    cancel_j2_drift: bool

    @classmethod
    def from_scenario(cls, flight: dict) -> "Desired":
        d = flight["desired"]
        return cls(d["delta_a_km"] * 1e3, d["delta_e"], math.radians(d["delta_i_deg"]),
                   math.radians(d["delta_raan_deg"]), math.radians(d["delta_u_deg"]),
                   math.radians(d["e_direction_deg"]), bool(d.get("cancel_j2_drift", True)))

    def i_vector(self, i_rad: float) -> tuple[float, float]:
        """Desired relative i-vector (rad): (Delta i, sin(i) Delta Omega)."""
        return self.delta_i_rad, math.sin(i_rad) * self.delta_raan_rad

    def e_vector(self, i_rad: float, argp_dot_rad_s: float = 0.0, lead_s: float = 0.0) -> tuple[float, float]:
        """Desired relative e-vector now, for it to have the desired phase ``lead_s`` later.

        The relative e-vector rotates at ``argp_dot`` (J2), so the vector to aim at now is the
        final one rotated back by ``argp_dot * lead_s``.
        """
        dix, diy = self.i_vector(i_rad)
        phase = math.atan2(diy, dix) + self.e_phase_from_i_rad - argp_dot_rad_s * lead_s
        return self.delta_e * math.cos(phase), self.delta_e * math.sin(phase)


@dataclass(frozen=True, slots=True)
class Relative:
    """Chaser minus target mean elements at one time, plus derived along-track quantities."""

    t_ns: int
    da_m: float
    dex: float
    dey: float
    di_rad: float
    draan_rad: float
    du_rad: float
    a_m: float            # target mean a (m)
    i_rad: float          # target mean i (rad)
    along_track_m: float  # mean along-track offset a (du + cos i dOmega) (m)
    drift_m_s: float      # its J2-secular rate of change (m/s)
    da_drift_free_m: float  # Delta a for which the mean along-track drift is zero (m)

    @property
    def de(self) -> float:
        return math.hypot(self.dex, self.dey)


def along_track_rate(target: MeanState, chaser: MeanState) -> float:
    """Secular rate of the mean along-track offset ``a (du + cos i dOmega)`` (m/s)."""
    return _rate(target, secular_rates(target.a_m, target.ex, target.ey, target.i_rad),
                 secular_rates(chaser.a_m, chaser.ex, chaser.ey, chaser.i_rad))


def _rate(target: MeanState, rt: tuple, rc: tuple) -> float:
    """:func:`along_track_rate` from the target's and the chaser's secular rates."""
    return target.a_m * ((rc[2] - rt[2]) + math.cos(target.i_rad) * (rc[0] - rt[0]))


def drift_slope(target: MeanState, rt: tuple | None = None) -> float:
    """d(along-track rate)/d(Delta a) (1/s): about -3/2 n (``rt``: the target's secular rates,
    when the caller has them)."""
    h = 1.0
    if rt is None:
        rt = secular_rates(target.a_m, target.ex, target.ey, target.i_rad)
    lo = _rate(target, rt, secular_rates(target.a_m - h, target.ex, target.ey, target.i_rad))
    hi = _rate(target, rt, secular_rates(target.a_m + h, target.ex, target.ey, target.i_rad))
    return (hi - lo) / (2 * h)


def relative(target: MeanState, chaser: MeanState) -> Relative:
    """Relative mean elements (both states at the same time)."""
    if target.t_ns != chaser.t_ns:
        raise ValueError("relative(): states at different times")
    du = wrap_pi(chaser.u_rad - target.u_rad)
    draan = wrap_pi(chaser.raan_rad - target.raan_rad)
    rt = secular_rates(target.a_m, target.ex, target.ey, target.i_rad)
    rate = _rate(target, rt, secular_rates(chaser.a_m, chaser.ex, chaser.ey, chaser.i_rad))
    slope = drift_slope(target, rt)
    da = chaser.a_m - target.a_m
    return Relative(target.t_ns, da, chaser.ex - target.ex, chaser.ey - target.ey,
                    chaser.i_rad - target.i_rad, draan, du, target.a_m, target.i_rad,
                    target.a_m * (du + math.cos(target.i_rad) * draan), rate, da - rate / slope)


def delta_a_target(rel: Relative, desired: Desired) -> float:
    """Delta a to hold when the along-track offset is where it should be (m)."""
    if desired.cancel_j2_drift:
        return desired.delta_a_m + rel.da_drift_free_m
    return desired.delta_a_m
