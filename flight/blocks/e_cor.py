"""Eccentricity correction block (e_cor).

Paper (AAS 23-296, "Maneuver Blocks" 4), mode ``paper``: operation 1 = +S firing of t_e1 at
the perigee (of the e-vector change wanted) and -S firings of t_e1/2 at 1/4 and 3/4 orbit
after it; operation 2 = -S of t_e2 at apogee and +S of t_e2/2 at 1/4 and 3/4 orbit. The
quarter-orbit pairs cancel each other's e-vector effect and restore a, so each operation
changes e by ``2 f t_e / v`` with no net Delta a (and an along-track offset of either sign).
It spends twice the minimum: mode ``pair`` (default) fires +S at u and -S at u + 180 deg,
each changing the e-vector the same way by ``2 f T / v``: half the delta-v, also no net Delta a.
"""
from __future__ import annotations

import math

from flight.blocks.common import BurnIntent, along_track_seconds_for_de, aim_along_track
from flight.orbit import TWO_PI


def e_error(dex_now: float, dey_now: float, e_goal: tuple[float, float]) -> tuple[float, float]:
    return e_goal[0] - dex_now, e_goal[1] - dey_now


def pair_first(e_need: tuple[float, float], first_sign: int, accel_m_s2: float, n_rad_s: float, a_m: float,
               max_s: float, min_s: float) -> BurnIntent | None:
    """First firing of a +S/-S pair: half of the e-vector change wanted (the second firing,
    opposite sign half an orbit later, is sized by Delta a and does the other half)."""
    mag = math.hypot(*e_need)
    dur = int(round(along_track_seconds_for_de(0.5 * mag, accel_m_s2, n_rad_s, a_m, max_s)))
    if dur < min_s:
        return None
    return BurnIntent("e_cor", "S", first_sign, dur, aim_along_track(first_sign, *e_need), None,
                      f"pair 1/2, |de| need {mag:.2e}")


def paper_operation(e_need: tuple[float, float], operation: int, accel_m_s2: float, n_rad_s: float, a_m: float,
                    max_s: float) -> list[BurnIntent]:
    """The paper's operation 1 or 2 as three firings: (main, quarter, three-quarter).

    Main firing length t_e from the e-vector change wanted (``|de| = 2 f t_e / v``), at most
    ``max_s``; compensations t_e/2 each (whole seconds, so t_e is even).
    """
    mag = math.hypot(*e_need)
    t_e = along_track_seconds_for_de(mag, accel_m_s2, n_rad_s, a_m, max_s)
    t_e = 2 * int(round(t_e / 2))
    if t_e < 2:
        return []
    sign = 1 if operation == 1 else -1
    u_main = aim_along_track(sign, *e_need)
    return [BurnIntent("e_cor", "S", sign, t_e, u_main, None, f"op{operation} main"),
            BurnIntent("e_cor", "S", -sign, t_e // 2, (u_main + 0.5 * math.pi) % TWO_PI, None, f"op{operation} 1/4"),
            BurnIntent("e_cor", "S", -sign, t_e // 2, (u_main + 1.5 * math.pi) % TWO_PI, None, f"op{operation} 3/4")]
