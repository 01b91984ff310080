"""Mission summary computed from a run's log only (OUT/log.mcap -> OUT/summary.json).

Keys (issue 5): ``ellipse_established``, ``rpo_days`` (start of the RAAN phase to the end of
the ellipse setup), ``phase_end_days`` (from separation = the scenario epoch), ``total_dv_mps``,
``dv_by_phase_mps`` (delta-v the thruster reported per firing, by the phase at its start),
``ellipse_km`` (peak-to-peak of the truth relative position in the target RSW frame over the
first 3 days of circumnavigation), ``max_burn_s``, ``min_gap_between_burns_s`` (end of one
firing to the start of the next, from the thruster's started/stopped events), ``min_soc``
(flight telemetry), ``min_rw_separation_km`` (smallest radial/cross-track distance after the
approach phase), ``wall_s`` (from the recording's metadata when present), ``messages``.
Extra keys: ``n_burns``, ``ellipse_centre_km``, ``min_rw_separation_first3d_km``,
``tc_rejected``, ``burns_refused``.
"""
from __future__ import annotations

import math

from interfaces.messages import (ClockGrantMsg, EventMsg, FlightTelemetryMsg, PhaseChangeMsg, RelativeStateMsg,
                                 TelecommandResponseMsg, ThrusterEventMsg)

DAY_NS = 86_400 * 1_000_000_000


def _read(mcap_path: str):
    from tools.runtime.mcap_io import read_messages

    return read_messages(mcap_path)


def _wall_s(mcap_path: str):
    try:
        from tools.runtime.mcap_io import read_metadata

        for rec in read_metadata(mcap_path).values():
            if "wall_s" in rec:
                return float(rec["wall_s"])
    except Exception:  # noqa: BLE001 - a log without metadata still gets a summary
        return None
    return None


def summarize_messages(messages, wall_s: float | None = None, window_days: float = 3.0) -> dict:
    """Summary from an iterable of (topic, msg, log_time_ns) in log-time order."""
    epoch = None
    n = 0
    phases: list[PhaseChangeMsg] = []
    started: dict[int, int] = {}
    burns: list[tuple[int, int, float]] = []
    soc = []
    rel: list[tuple[int, tuple]] = []
    tc_rejected = 0
    refused = 0
    first_t = None
    for topic, msg, t in messages:
        n += 1
        first_t = t if first_t is None else min(first_t, t)
        if isinstance(msg, ClockGrantMsg) and epoch is None:
            epoch = msg.epoch_ns
        elif isinstance(msg, PhaseChangeMsg):
            phases.append(msg)
        elif isinstance(msg, ThrusterEventMsg):
            if msg.kind == "started":
                started[msg.burn_id] = msg.t_ns
            elif msg.kind == "stopped" and msg.burn_id in started:
                burns.append((started.pop(msg.burn_id), msg.t_ns, msg.dv_m_s))
        elif isinstance(msg, FlightTelemetryMsg):
            soc.append(msg.soc)
        elif isinstance(msg, RelativeStateMsg):
            rel.append((msg.t_ns, msg.r_chaser_target_rsw_m))
        elif isinstance(msg, TelecommandResponseMsg):
            tc_rejected += 0 if msg.accepted else 1
        elif isinstance(msg, EventMsg) and msg.event_id.startswith("burn_refused"):
            refused += 1
    if epoch is None:
        epoch = first_t or 0
    phases.sort(key=lambda p: p.t_ns)
    burns.sort()
    starts = {p.to_phase: p.t_ns for p in phases}
    ends = {p.from_phase: p.t_ns for p in phases}

    def phase_at(t_ns: int) -> str:
        cur = "commissioning"
        for p in phases:
            if p.t_ns <= t_ns:
                cur = p.to_phase
        return cur

    dv_by: dict[str, float] = {}
    for b in burns:
        ph = phase_at(b[0])
        ph = "keeping" if ph == "circumnavigation" else ph   # firings in circumnavigation: ellipse keeping
        dv_by[ph] = dv_by.get(ph, 0.0) + b[2]
    out: dict = {
        "ellipse_established": "circumnavigation" in starts,
        "rpo_days": ((ends["ellipse_setup"] - starts["raan"]) / DAY_NS
                     if "raan" in starts and "ellipse_setup" in ends else None),
        "phase_end_days": {k: (v - epoch) / DAY_NS for k, v in ends.items()},
        "total_dv_mps": sum(b[2] for b in burns),
        "dv_by_phase_mps": dv_by,
        "ellipse_km": None,
        "max_burn_s": max(((b[1] - b[0]) / 1e9 for b in burns), default=0.0),
        "min_gap_between_burns_s": min(((b2[0] - b1[1]) / 1e9 for b1, b2 in zip(burns, burns[1:])), default=None),
        "min_soc": min(soc) if soc else None,
        "min_rw_separation_km": None,
        "wall_s": wall_s,
        "messages": n,
        "n_burns": len(burns),
        "tc_rejected": tc_rejected,
        "burns_refused": refused,
    }
    if "circumnavigation" in starts:
        t0 = starts["circumnavigation"]
        w = [r for t, r in rel if t0 <= t <= t0 + window_days * DAY_NS]
        if w:
            axes = list(zip(*w))
            out["ellipse_km"] = {name: (max(ax) - min(ax)) / 1e3
                                 for name, ax in zip(("radial", "along_track", "cross_track"), axes)}
            out["ellipse_centre_km"] = {name: sum(ax) / len(ax) / 1e3
                                        for name, ax in zip(("radial", "along_track", "cross_track"), axes)}
            out["min_rw_separation_first3d_km"] = min(math.hypot(r[0], r[2]) for r in w) / 1e3
    if "approach" in ends:
        t0 = ends["approach"]
        w = [r for t, r in rel if t >= t0]
        if w:
            out["min_rw_separation_km"] = min(math.hypot(r[0], r[2]) for r in w) / 1e3
    return out


def compute_summary(mcap_path: str) -> dict:
    """Summary dict of a run log (see the module docstring for the keys)."""
    return summarize_messages(_read(str(mcap_path)), _wall_s(str(mcap_path)))
