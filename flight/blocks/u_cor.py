"""Argument-of-latitude correction block (u_cor): along-track firings, short coast, reversed.

Paper (AAS 23-296, "Maneuver Blocks" 2): change the altitude so the period difference
closes the along-track distance, with a short coast so J2 barely moves the node. Sized
here from the current mean along-track offset y and its J2 drift: the Delta a that brings
y to ``y_goal`` in ``horizon_s`` is ``Delta a* + (y_goal - y) / (k T)`` (k = d y_dot / d Delta a,
about -3/2 n), clipped; once y is there the goal is the drift-free Delta a* again (the
reversed firing). Each firing is placed in orbit to help the e-vector (double duty).
"""
from __future__ import annotations

import enum
import math

from flight.blocks import raan_cor
from flight.blocks.common import BurnIntent, along_track_step
from flight.targets import Relative

#: A coasting transfer with ``top_up`` resumes its series when Delta a is short of the hold
#: level by more than this many times the series tolerance (hysteresis: no chatter at the edge).
TOP_UP_FACTOR = 2.0


def da_goal_m(rel: Relative, da_hold_m: float, y_goal_m: float, horizon_s: float, slope_1_s: float,
              y_tol_m: float, max_offset_m: float) -> float:
    """Delta a (m) to fly now: ``da_hold_m`` (drift-free + desired) once |y - y_goal| <= y_tol."""
    err = y_goal_m - rel.along_track_m
    if abs(err) <= y_tol_m:
        return da_hold_m
    off = err / (slope_1_s * horizon_s)
    return da_hold_m + max(-max_offset_m, min(max_offset_m, off))


class TransferState(enum.Enum):
    """Where an along-track transfer is: sizing, first series, coast, reversed series, finished."""

    START = "start"
    SERIES = "series"
    HOLD = "hold"
    REVERSE = "reverse"
    DONE = "done"


class AlongTrackTransfer:
    """Along-track transfer: firing series to a hold Delta a, coast, reversed series.

    The structure the paper gives both Omega_cor (long coast) and u_cor (short coast). The
    hold level is sized from the current offset (``raan_cor.hold_level_m``), the reversed
    series starts at the time solved by ``raan_cor.raise_start_ns`` so that the mean
    along-track offset arrives at ``y_goal_m`` when Delta a is back at its final value:
    errors of the hold level are absorbed by the coast time. Each firing is placed in the
    orbit where it also helps the e-vector. ``min_first_da_m`` forces a first firing of at
    least that much Delta a (e_cor pairs: its half of the e-vector change).

    With ``top_up`` the series is closed loop during the coast too: if the onboard Delta a
    (which an uplink corrects when a firing delivered less than booked) is short of the
    hold level by more than :data:`TOP_UP_FACTOR` times the series tolerance before the
    reversed series, the series resumes (``n_top_ups`` counts the firings); the coast time
    absorbs the delay, as it absorbs any error of the hold level.
    """

    def __init__(self, block: str, y_goal_m: float, horizon_s: float, max_offset_m: float,
                 min_first_da_m: float = 0.0, start_ns: int | None = None, top_up: bool = False) -> None:
        self.block = block
        self.y_goal_m = y_goal_m
        self.horizon_s = horizon_s
        self.max_offset_m = max_offset_m
        self.min_first_da_m = min_first_da_m
        self.top_up = top_up
        self.n_top_ups = 0
        self.state = TransferState.START
        self.hold_da_m = 0.0
        self.raise_ns: int | None = None
        #: planned end of the transfer (updated once the reversed series is timed)
        self.end_plan_ns: int | None = None if start_ns is None else start_ns + int(horizon_s * 1e9)

    @property
    def done(self) -> bool:
        return self.state is TransferState.DONE

    def step(self, rel: Relative, now_ns: int, da_final_m: float, e_need: tuple[float, float], accel_m_s2: float,
             n_rad_s: float, max_s: float, min_s: float, min_s_final: float, charging_orbits: float,
             slope_1_s: float) -> tuple[BurnIntent | None, int | None]:
        """``(intent or None, wake-up hint ns or None)`` for the next firing."""
        period_ns = int(2 * math.pi / n_rad_s * 1e9)
        if self.state is TransferState.START:
            self.hold_da_m = raan_cor.hold_level_m(rel, self.y_goal_m, self.horizon_s, slope_1_s, self.max_offset_m)
            need = self.hold_da_m - rel.da_m
            if abs(need) < self.min_first_da_m:
                sgn = math.copysign(1.0, need) if need else (-1.0 if rel.along_track_m < self.y_goal_m else 1.0)
                self.hold_da_m = rel.da_m + sgn * self.min_first_da_m
            self.state = TransferState.SERIES
            self.end_plan_ns = now_ns + int(self.horizon_s * 1e9)
        tol = max(2.0 * accel_m_s2 * min_s_final / n_rad_s, 0.1 * abs(self.hold_da_m - da_final_m))
        if self.state is TransferState.HOLD and self.top_up:
            # short of the hold level (not beyond it): the series tops it up
            short = abs(self.hold_da_m - da_final_m) - abs(rel.da_m - da_final_m)
            if short > TOP_UP_FACTOR * tol and (self.raise_ns is None or now_ns < self.raise_ns - period_ns):
                it = along_track_step(self.block, self.hold_da_m, rel.da_m, e_need, accel_m_s2, n_rad_s, max_s, min_s,
                                      note=f"top-up: Delta a {rel.da_m:+.0f} m, short of the hold "
                                           f"{self.hold_da_m:+.0f} m")
                if it is not None:
                    self.n_top_ups += 1
                    self.state = TransferState.SERIES
                    return it, None
        if self.state is TransferState.SERIES:
            if abs(self.hold_da_m - rel.da_m) > tol:
                it = along_track_step(self.block, self.hold_da_m, rel.da_m, e_need, accel_m_s2, n_rad_s, max_s, min_s,
                                      note=f"series to hold Delta a {self.hold_da_m:+.0f} m")
                if it is not None:
                    return it, None
            self.state = TransferState.HOLD
        if self.state is TransferState.HOLD:
            per_burn = 2.0 * accel_m_s2 * max_s / n_rad_s
            cycle_s = (charging_orbits + 1.0) * period_ns * 1e-9 + max_s
            t_r = raan_cor.raise_start_ns(rel, now_ns, self.y_goal_m, da_final_m, per_burn, cycle_s, slope_1_s)
            self.raise_ns = t_r
            n_rev = max(1, math.ceil(abs(da_final_m - rel.da_m) / per_burn))
            self.end_plan_ns = t_r + int(cycle_s * 1e9) * n_rev
            if now_ns < t_r - period_ns:
                return None, t_r - period_ns
            self.state = TransferState.REVERSE
            it = along_track_step(self.block, da_final_m, rel.da_m, e_need, accel_m_s2, n_rad_s, max_s, min_s_final,
                                  note="reversed series", not_before_ns=t_r - period_ns // 2)
            if it is None:
                self.state = TransferState.DONE
            return it, None
        if self.state is TransferState.REVERSE:
            it = along_track_step(self.block, da_final_m, rel.da_m, e_need, accel_m_s2, n_rad_s, max_s, min_s_final,
                                  note="reversed series")
            if it is None:
                self.state = TransferState.DONE
            return it, None
        return None, None
