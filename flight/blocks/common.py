"""What every maneuver block shares: the burn intent and the sizing of one firing.

A block says *what* one firing should do (axis, sign, length to the second, where in the
orbit); the controller turns it into a timed request and the scheduler checks the rules.
Sizing uses the near-circular Gauss equations (:mod:`flight.orbit`), finite arcs included:
an along-track firing of length T changes a by ``2 f T / n`` and the e-vector by
``(2 f T / v) sinc(nT/2)`` towards its mid-arc argument of latitude (the opposite way for
a negative firing); a cross-track firing changes the i-vector (Delta i, sin i Delta Omega)
by ``(f T / v) sinc(nT/2)`` towards its mid-arc latitude.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from flight.orbit import TWO_PI


@dataclass(frozen=True, slots=True)
class BurnIntent:
    """One firing a block wants: axis/sign, whole seconds, centred on ``u_center_rad``."""

    block: str
    axis: str
    sign: int
    duration_s: int
    u_center_rad: float
    not_before_ns: int | None = None
    note: str = ""


def sinc_arc(n_rad_s: float, duration_s: float) -> float:
    """Efficiency of a finite arc centred on the ideal point: sin(x)/x, x = nT/2."""
    x = 0.5 * n_rad_s * duration_s
    return 1.0 if x < 1e-9 else math.sin(x) / x


def along_track_seconds_for_da(da_m: float, accel_m_s2: float, n_rad_s: float) -> float:
    """Firing time (s) that changes a by |da_m| (da = 2 f T / n)."""
    return abs(da_m) * n_rad_s / (2.0 * accel_m_s2)


def along_track_seconds_for_de(de: float, accel_m_s2: float, n_rad_s: float, a_m: float, max_s: float) -> float:
    """Firing time (s) whose e-vector change is |de| (|de| = 2 f T sinc / v), at most max_s."""
    v = n_rad_s * a_m
    t = abs(de) * v / (2.0 * accel_m_s2)
    for _ in range(5):  # fixed point for the arc loss
        t = min(max_s, abs(de) * v / (2.0 * accel_m_s2 * sinc_arc(n_rad_s, t)))
    return t


def aim_along_track(sign: int, dex: float, dey: float) -> float:
    """Mid-arc u (rad) at which an along-track firing of ``sign`` pushes the e-vector along (dex, dey)."""
    phase = math.atan2(dey, dex) if (dex or dey) else 0.0
    return (phase if sign > 0 else phase + math.pi) % TWO_PI


def along_track_step(block: str, da_goal_m: float, da_now_m: float, e_need: tuple[float, float],
                     accel_m_s2: float, n_rad_s: float, max_s: float, min_s: float, note: str = "",
                     not_before_ns: int | None = None) -> BurnIntent | None:
    """One along-track firing moving Delta a toward ``da_goal_m`` (to the second), placed
    in the orbit where it also moves the relative e-vector along ``e_need`` (double duty).
    None if the firing would be shorter than ``min_s``."""
    need = da_goal_m - da_now_m
    t = along_track_seconds_for_da(need, accel_m_s2, n_rad_s)
    dur = int(round(min(max_s, t)))
    if dur < min_s:
        return None
    sign = 1 if need > 0 else -1
    return BurnIntent(block, "S", sign, dur, aim_along_track(sign, *e_need), not_before_ns,
                      note or f"da {da_now_m:+.1f} -> {da_goal_m:+.1f} m")
