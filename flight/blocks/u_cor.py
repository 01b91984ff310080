"""Argument-of-latitude correction block (u_cor): along-track firings, short coast, reversed.

Paper (AAS 23-296, "Maneuver Blocks" 2): change the altitude so the period difference
closes the along-track distance, with a short coast so J2 barely moves the node. Sized
here from the current mean along-track offset y and its J2 drift: the Delta a that brings
y to ``y_goal`` in ``horizon_s`` is ``Delta a* + (y_goal - y) / (k T)`` (k = d y_dot / d Delta a,
about -3/2 n), clipped; once y is there the goal is the drift-free Delta a* again (the
reversed firing). Each firing is placed in orbit to help the e-vector (double duty).
"""
from __future__ import annotations

from flight.targets import Relative


def da_goal_m(rel: Relative, da_hold_m: float, y_goal_m: float, horizon_s: float, slope_1_s: float,
              y_tol_m: float, max_offset_m: float) -> float:
    """Delta a (m) to fly now: ``da_hold_m`` (drift-free + desired) once |y - y_goal| <= y_tol."""
    err = y_goal_m - rel.along_track_m
    if abs(err) <= y_tol_m:
        return da_hold_m
    off = err / (slope_1_s * horizon_s)
    return da_hold_m + max(-max_offset_m, min(max_offset_m, off))
