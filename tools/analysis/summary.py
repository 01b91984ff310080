"""Mission summary computed from a run's log only (OUT/log.mcap -> OUT/summary.json).

One pass over the log (:mod:`tools.analysis.logdata`); the report reads this summary instead of
computing its own figures. Times in ``*_days`` / ``*_t_days`` are days since the scenario epoch
(separation).

Keys (issue 5): ``ellipse_established``, ``rpo_days`` (start of the RAAN phase to the end of the
ellipse setup), ``phase_end_days``, ``total_dv_mps``, ``dv_by_phase_mps`` (delta-v the truth
delivered per firing, from its ``epg/sim/firing`` record, never the thruster's report, which a
fault can make the commanded one; older logs: the thruster's 'stopped' events,
:mod:`tools.analysis.logdata`; by the phase at the firing's start, for whatever phases the run
has: ``keeping`` appears when the flight software keeps the ellipse), ``max_burn_s``, ``min_gap_between_burns_s``
(end of one firing to the start of the next), ``min_soc``, ``wall_s``, ``messages``, ``n_burns``,
``tc_rejected``, ``burns_refused``.

Safety figures (issue 10), all from the truth evaluated densely every 10 s
(:func:`tools.analysis.dense.dense_relative`: interpolation of the logged truth that agrees with
a re-propagation by the truth model to 0.13 m), never from the 600 s samples alone:

* ``ellipse_km`` / ``ellipse_centre_km``: peak-to-peak and mean of the relative position in the
  target RSW frame over window ``first3d`` (the first 3 days of circumnavigation; ``ellipse_window``);
* ``min_rw_separation_km`` (radial–cross-track distance sqrt(R² + W²)) and ``min_range_km``,
  each with ``_t_days``, over window ``after_approach`` (end of the approach to the end of the
  run); the same with ``_circumnavigation`` (start of circumnavigation to the end of the run,
  keeping included) and ``_first3d`` inserted before ``_km`` / ``_t_days``;
* ``safety_windows``: each window's [from, to] in days; ``safety_method``: how and how accurately;
* ``min_rw_separation_sampled_km``: the 600 s samples' figure over ``after_approach``, beside it;
* ``thrust_loss`` (when ``epg run`` or ``epg safety`` computed it): the worst case of
  :mod:`tools.analysis.thrust_loss`.
"""
from __future__ import annotations

import numpy as np

from interfaces.timeutil import NS_PER_DAY

DAY_NS = NS_PER_DAY
FIRST_DAYS = 3.0
#: Phases that count as "in the ellipse" (circumnavigation and what follows it).
ELLIPSE_PHASES = ("circumnavigation", "keeping")
METHOD = ("truth every 10 s: degree-7 Hermite of the logged truth (600 s) in the target RSW frame, "
          "firings' Clohessy-Wiltshire response subtracted; max 0.13 m from a re-propagation with the "
          "truth model measured on the default run")


def _days(data, t_ns):
    return None if t_ns is None else (int(t_ns) - data.epoch_ns) / DAY_NS


def _minimum(dr, values: np.ndarray, data) -> tuple[float | None, float | None]:
    if not len(values):
        return None, None
    k = int(np.argmin(values))
    return float(values[k]) / 1e3, _days(data, dr.t_ns[k])


def windows_of(data) -> dict:
    """The safety windows {name: (t0_ns, t1_ns)} of a run (module docstring); empty before the approach ends."""
    starts = {to: t for t, _, to, _ in reversed(data.phase_changes)}
    ends = {fr: t for t, fr, _, _ in reversed(data.phase_changes)}
    t_end = int(data.truth["target"].t_ns[-1]) if len(data.truth["target"].t_ns) else None
    if t_end is None:
        return {}
    circ = min((starts[p] for p in ELLIPSE_PHASES if p in starts), default=None)
    out = {}
    if "approach" in ends:
        out["after_approach"] = (ends["approach"], t_end)
    if circ is not None:
        out["circumnavigation"] = (circ, t_end)
        out["first3d"] = (circ, min(circ + round(FIRST_DAYS * DAY_NS), t_end))
    return out


def dense_for(data):
    """The dense relative trajectory over every safety window (None if there is none)."""
    from tools.analysis.dense import dense_relative

    w = windows_of(data)
    if not w:
        return None
    return dense_relative(data, min(a for a, _ in w.values()), max(b for _, b in w.values()))


def summarize(data, dense=None) -> dict:
    """Summary dict of a :class:`tools.analysis.logdata.LogData` (module docstring).

    ``dense``: a :class:`tools.analysis.dense.DenseRelative` covering the run after the approach
    (computed here when not given).
    """
    from tools.analysis.dense import dense_relative

    phases = data.phase_changes
    starts = {to: t for t, _, to, _ in reversed(phases)}
    ends = {fr: t for t, fr, _, _ in reversed(phases)}
    burns = data.burns
    dv_by: dict[str, float] = {}
    for b, ph in zip(burns, data.phase_at([b.start_ns for b in burns]) if burns else []):
        ph = "keeping" if ph == "circumnavigation" else ph   # firings in circumnavigation keep the ellipse
        dv_by[ph] = dv_by.get(ph, 0.0) + b.dv_m_s
    soc = data.tm.get("soc", [])
    circ = min((starts[p] for p in ELLIPSE_PHASES if p in starts), default=None)
    out: dict = {
        "ellipse_established": circ is not None,
        "rpo_days": ((ends["ellipse_setup"] - starts["raan"]) / DAY_NS
                     if "raan" in starts and "ellipse_setup" in ends else None),
        "phase_end_days": {k: (v - data.epoch_ns) / DAY_NS for k, v in sorted(ends.items(), key=lambda kv: kv[1])},
        "total_dv_mps": float(sum(b.dv_m_s for b in burns)),
        # the paper's figure: the delta-v of the RPO (every firing before the circumnavigation);
        # ellipse keeping (which the paper does not fly) apart
        "rpo_dv_mps": float(sum(v for k, v in dv_by.items() if k != "keeping")),
        "keeping_dv_mps": float(dv_by.get("keeping", 0.0)),
        "dv_by_phase_mps": dv_by,
        "ellipse_km": None,
        "max_burn_s": max(((b.stop_ns - b.start_ns) / 1e9 for b in burns), default=0.0),
        "min_gap_between_burns_s": min(((b2.start_ns - b1.stop_ns) / 1e9 for b1, b2 in zip(burns, burns[1:])),
                                       default=None),
        "min_soc": float(np.min(soc)) if len(soc) else None,
        "min_rw_separation_km": None,
        "min_rw_separation_t_days": None,
        "min_range_km": None,
        "min_range_t_days": None,
        "wall_s": data.wall_s,
        "messages": data.messages,
        "n_burns": len(burns),
        "tc_rejected": data.tc_rejected,
        "burns_refused": data.burns_refused,
    }
    windows = windows_of(data)
    if windows:
        t0 = min(w[0] for w in windows.values())
        t_end = max(w[1] for w in windows.values())
        dr_all = dense if dense is not None else dense_relative(data, t0, t_end)
        out["safety_windows"] = {k: [_days(data, a), _days(data, b)] for k, (a, b) in windows.items()}
        out["safety_method"] = METHOD
        for key, (a, b) in windows.items():
            dr = dr_all.window(a, b)
            suffix = "" if key == "after_approach" else f"_{key}"
            for name, values in (("min_rw_separation", dr.rw_m), ("min_range", dr.range_m)):
                km, t_days = _minimum(dr, values, data)
                out[f"{name}{suffix}_km"] = km
                out[f"{name}{suffix}_t_days"] = t_days
            if key == "first3d" and len(dr.t_ns):
                axes = ("radial", "along_track", "cross_track")
                out["ellipse_km"] = dict(zip(axes, (np.ptp(dr.r_m, axis=0) / 1e3).tolist()))
                out["ellipse_window"] = "first3d"
                out["ellipse_centre_km"] = dict(zip(axes, (dr.r_m.mean(axis=0) / 1e3).tolist()))
        rel = data.rel
        a, b = windows.get("after_approach", (t0, t_end))
        m = (rel.t_ns >= a) & (rel.t_ns <= b)
        if m.any():
            out["min_rw_separation_sampled_km"] = float(np.hypot(rel.r_m[m, 0], rel.r_m[m, 2]).min()) / 1e3
    return out


def compute_summary(mcap_path: str, data=None) -> dict:
    """Summary dict of a run log (see the module docstring for the keys)."""
    from tools.analysis import logdata

    return summarize(data if data is not None else logdata.load(str(mcap_path)))
