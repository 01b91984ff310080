"""RAAN correction block (Omega_cor): along-track series, coast, reversed series.

Paper (AAS 23-296, "Maneuver Blocks" 1): the chaser changes its altitude and lets J2
(Omega-dot ~ a^-7/2) turn the node back: ``d(Delta Omega)/dt = -7/2 Omega_dot Delta a / a``;
the same altitude offset drives the along-track offset at ``-3/2 n Delta a`` (about 383 deg
of Delta u per deg of Delta Omega), so the commissioning drift undoes both together. Here:

- *lower/raise series*: along-track firings to the hold level, each placed where it also
  builds the relative e-vector the ellipse needs (double duty, :func:`common.along_track_step`);
- *hold level*: sized so that the coast brings the mean along-track offset to the reserve
  (``y_goal``) in the planned phase duration: ``Delta a_h = Delta a + ((y_goal - y)/T - y_dot)/k``
  with ``k = d(y_dot)/d(Delta a)``;
- *reversed series*: its start time is solved so that the along-track offset reaches the
  reserve exactly when Delta a is back at its drift-free value (:func:`raise_start_ns`).
"""
from __future__ import annotations

import math

from flight.targets import Relative


def hold_level_m(rel: Relative, y_goal_m: float, duration_s: float, slope_1_s: float, max_offset_m: float) -> float:
    """Delta a (m) to hold for ``duration_s`` so the along-track offset reaches ``y_goal_m``."""
    da = rel.da_m + ((y_goal_m - rel.along_track_m) / duration_s - rel.drift_m_s) / slope_1_s
    lo, hi = rel.da_drift_free_m - max_offset_m, rel.da_drift_free_m + max_offset_m
    return min(hi, max(lo, da))


def raise_start_ns(rel: Relative, now_ns: int, y_goal_m: float, da_final_m: float, da_per_burn_m: float,
                   cycle_s: float, slope_1_s: float) -> int:
    """When to start the reversed series so the along-track offset is ``y_goal_m`` at its end.

    Model: firings of at most ``da_per_burn_m`` every ``cycle_s``; between them the offset drifts
    at ``y_dot(Delta a) = y_dot_now + k (Delta a - Delta a_now)``; after the last one Delta a is
    ``da_final_m``. Solved in closed form (linear in the start time).
    """
    rate_now = rel.drift_m_s
    total = da_final_m - rel.da_m
    n_burns = max(1, math.ceil(abs(total) / da_per_burn_m - 1e-9))
    step = total / n_burns
    y_series = 0.0
    for k in range(n_burns - 1):
        da_k = rel.da_m + (k + 1) * step
        y_series += (rate_now + slope_1_s * (da_k - rel.da_m)) * cycle_s
    if abs(rate_now) < 1e-9:
        return now_ns
    dt = (y_goal_m - rel.along_track_m - y_series) / rate_now
    return now_ns + int(max(0.0, dt) * 1e9)


def coast_duration_s(rel: Relative, y_goal_m: float, hold_da_m: float, slope_1_s: float) -> float:
    """Coast time (s) at ``hold_da_m`` that brings the along-track offset to ``y_goal_m`` (inf if never)."""
    rate = rel.drift_m_s + slope_1_s * (hold_da_m - rel.da_m)
    dy = y_goal_m - rel.along_track_m
    if rate == 0 or dy / rate <= 0:
        return math.inf
    return dy / rate


def plan_hold(rel: Relative, y_goal_m: float, max_duration_s: float, slope_1_s: float, max_offset_m: float,
              da_final_m: float, e_need_after, n_rad_s: float, arc_efficiency: float = 0.96,
              step_m: float = 25.0) -> tuple[float, float]:
    """Hold level and coast time for the RAAN phase, doing double duty on the e-vector.

    The along-track firings of the series (to the hold level and back) change the relative
    e-vector by up to ``2 dv / v`` (times the arc efficiency), with ``dv = n |da| / 2``. The
    shallowest hold that reaches ``y_goal_m`` within ``max_duration_s`` is the cheapest in
    delta-v; if its firings cannot also build the e-vector change still needed at the end
    (``e_need_after(T)``: the vector, for a coast of T seconds), a deeper hold is chosen: the
    e_cor delta-v it saves is more than the extra along-track delta-v, and the phase is shorter.
    Returns ``(hold_da_m, coast_s)``.
    """
    h0 = hold_level_m(rel, y_goal_m, max_duration_s, slope_1_s, max_offset_m)
    sign = math.copysign(1.0, h0 - da_final_m) if h0 != da_final_m else -1.0
    v = n_rad_s * rel.a_m
    h = h0
    best = (h0, min(max_duration_s, coast_duration_s(rel, y_goal_m, h0, slope_1_s)))
    while abs(h - da_final_m) <= max_offset_m:
        t = coast_duration_s(rel, y_goal_m, h, slope_1_s)
        if math.isfinite(t) and t <= max_duration_s * 1.0001:
            dv = 0.5 * n_rad_s * (abs(h - rel.da_m) + abs(da_final_m - h))
            cap = 2.0 * dv / v * arc_efficiency
            need = math.hypot(*e_need_after(t))
            best = (h, t)
            if cap >= need:
                return best
        h += sign * step_m
    return best
