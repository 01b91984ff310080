"""Fast mean-element mission harness for tuning the flight strategy (seconds, not hours).

Drives the real :class:`flight.controller.FlightController` with stand-ins for the truth
simulator and the ground:

- truth: mean elements of both spacecraft under J2 secular rates, a simple drag decay
  ``da/dt = -rho (Cd A / m) sqrt(mu a)`` (constant density) and finite burns integrated in
  10-s pieces with the near-circular Gauss equations;
- GNSS fixes every 60 s (Keplerian from the mean elements, 5 m noise), cylindrical-shadow
  illumination, thruster events (accepted/started/stopped);
- uplinks every 175 +- 20 min: truth mean elements plus Gaussian noise of the ground's
  1-sigma, 10 min latency; frames are passed through a stand-in verifier.

Not a validation of physics (it shares the Gauss kernel with flight); the full truth run
(``epg run --in-process``) is. Usage: ``python tests/support/harness.py [--days N] [--seed S]``.
"""
from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from flight.controller import FlightController
from flight.orbit import MeanState, burn_effect, propagate
from interfaces.astro.constants import G0_M_S2, MU_EARTH_M3_S2
from interfaces.astro.elements import keplerian_to_cartesian
from interfaces.messages import (GnssFixMsg, IlluminationMsg, PhaseChangeMsg, ThrustCommandMsg, ThrusterEventMsg,
                                 UplinkFrameMsg, FlightTelemetryMsg, EventMsg)
from interfaces.scenario import load, resolve
from interfaces.scenario_config import MissionConfig, build

S = 1_000_000_000
RHO = 4e-13
SIGMA = (1.5, 2e-6, 2e-6, 2e-6, 3e-6, 2e-6)


class PassVerifier:
    """Stand-in for flight.telecommand.UplinkVerifier: frames are hex JSON."""

    def verify(self, frame: bytes, now_ns: int):
        return True, "accepted", json.loads(frame.decode())

    def drain_events(self):
        return []


def _cart(s: MeanState):
    e = math.hypot(s.ex, s.ey)
    argp = math.atan2(s.ey, s.ex)
    m = s.u_rad - argp
    nu = m + 2 * e * math.sin(m)
    r, v = keplerian_to_cartesian(s.a_m, e, s.i_rad, s.raan_rad, argp, nu)
    return np.asarray(r), np.asarray(v)


def rel_rsw(t: MeanState, c: MeanState) -> tuple[float, float, float]:
    """Linear relative position in the target RSW frame from mean element differences (m)."""
    a = t.a_m
    du = (c.u_rad - t.u_rad + math.pi) % (2 * math.pi) - math.pi
    dO = (c.raan_rad - t.raan_rad + math.pi) % (2 * math.pi) - math.pi
    dex, dey = c.ex - t.ex, c.ey - t.ey
    dix, diy = c.i_rad - t.i_rad, math.sin(t.i_rad) * dO
    u = t.u_rad
    x = (c.a_m - a) - a * (dex * math.cos(u) + dey * math.sin(u))
    y = a * (du + math.cos(t.i_rad) * dO) + 2 * a * (dex * math.sin(u) - dey * math.cos(u))
    z = a * (dix * math.sin(u) - diy * math.cos(u))
    return x, y, z


def run(days: float | None = None, seed: int = 1, scenario: str | None = None, overrides: dict | None = None,
        verbose: bool = True) -> dict:
    sc = load(resolve(scenario))
    d = json.loads(json.dumps(sc.data))
    if overrides:
        for k, v in overrides.items():
            node = d
            *path, last = k.split(".")
            for p in path:
                node = node.setdefault(p, {})
            node[last] = v
    epoch = sc.epoch_ns
    days = days if days is not None else d["scenario"]["duration_days"]
    end = epoch + int(days * 86400 * S)
    rng = np.random.default_rng(seed)
    el = d["target"]["initial_elements"]
    i = math.radians(el["i_deg"])
    raan = math.radians(el["raan_deg"])
    # mean elements near the paper's osculating set (mission-physics notes: mean a 6922.5 km, e 8.2e-4)
    tgt = MeanState(epoch, el["a_km"] * 1e3 - 3180.0, 0.00082, 0.0, i, raan, 0.0)
    sep = d["chaser"]["separation"]
    cha = MeanState(epoch, tgt.a_m + sep["delta_a_km"] * 1e3, tgt.ex + sep["delta_e"], 0.0, i, raan, 0.0)
    th = d["chaser"]["thruster"]
    mass = d["chaser"]["mass_kg"]
    prop = th["total_impulse_n_s"] / (th["isp_s"] * G0_M_S2)
    b_t = d["target"]["cd"] * d["target"]["drag_area_m2"] / d["target"]["mass_kg"]
    area_c = d["chaser"]["cd"] * d["chaser"]["drag_area_m2"]

    fc = FlightController(build(MissionConfig, d), np.random.default_rng(seed + 100), verifier=PassVerifier())
    fc.reset(epoch)
    wake = fc.next_wakeup_ns()
    cmds: list[ThrustCommandMsg] = []
    burns_done: list[tuple[int, int, str, int, float, str]] = []
    phases: list[PhaseChangeMsg] = []
    events: list[EventMsg] = []
    soc: list[float] = []
    rel_log: list[tuple[int, float, float, float]] = []
    next_contact = epoch + int(rng.uniform(155, 195) * 60 * S)
    pending_uplinks: list[tuple[int, dict]] = []
    seq = 0
    n_updates = 0
    wall0 = time.perf_counter()
    t = epoch
    step = 60 * S
    inbox: list = []
    arc_a: list[float] = []
    while t < end:
        t_next = t + step
        # --- truth over (t, t_next]: burns in 10-s pieces
        active = [c for c in cmds if c.start_ns < t_next and c.stop_ns > t]
        edges = sorted({t, t_next, *(x for c in active for x in (c.start_ns, c.stop_ns) if t < x < t_next)})
        for lo, hi in zip(edges[:-1], edges[1:]):
            burn = next((c for c in active if c.start_ns <= lo and c.stop_ns >= hi), None)
            dt = (hi - lo) / S
            if burn is None:
                cha = propagate(cha, hi)
            else:
                sub = lo
                while sub < hi:
                    h = min(hi, sub + 10 * S)
                    dur = (h - sub) / S
                    acc = burn.sign * burn.thrust_n / mass
                    e_ = burn_effect(cha.a_m, cha.i_rad, cha.u_rad, dur, acc, burn.axis, ex=cha.ex, ey=cha.ey)
                    cha = propagate(cha, h)
                    cha = MeanState(h, cha.a_m + e_["da_m"], cha.ex + e_["dex"], cha.ey + e_["dey"],
                                    cha.i_rad + e_["di_rad"], cha.raan_rad + e_["draan_rad"], cha.u_rad + e_["du_rad"])
                    mass -= burn.thrust_n * dur / (th["isp_s"] * G0_M_S2)
                    prop -= burn.thrust_n * dur / (th["isp_s"] * G0_M_S2)
                    sub = h
        tgt = propagate(tgt, t_next)
        # drag decay
        dt = step / S
        tgt = MeanState(tgt.t_ns, tgt.a_m - RHO * b_t * math.sqrt(MU_EARTH_M3_S2 * tgt.a_m) * dt,
                        tgt.ex, tgt.ey, tgt.i_rad, tgt.raan_rad, tgt.u_rad)
        cha = MeanState(cha.t_ns, cha.a_m - RHO * area_c / mass * math.sqrt(MU_EARTH_M3_S2 * cha.a_m) * dt,
                        cha.ex, cha.ey, cha.i_rad, cha.raan_rad, cha.u_rad)
        t = t_next
        # --- thruster events
        for c in cmds:
            if c.start_ns == t or (t - step < c.start_ns <= t):
                inbox.append(ThrusterEventMsg(c.start_ns, c.burn_id, "started", "", 0.0, prop, mass))
            if t - step < c.stop_ns <= t:
                dv = c.thrust_n * (c.stop_ns - c.start_ns) / S / mass
                inbox.append(ThrusterEventMsg(c.stop_ns, c.burn_id, "stopped", "", dv, prop, mass))
                burns_done.append((c.start_ns, c.stop_ns, c.axis, c.sign, dv, c.block))
        cmds = [c for c in cmds if c.stop_ns > t]
        # --- sensors
        r, v = _cart(cha)
        r_n = r + rng.normal(0, 5.0, 3)
        inbox.append(GnssFixMsg(t, "chaser", tuple(r_n), tuple(v + rng.normal(0, 0.05, 3)), 5.0, 0.05))
        ang = 2 * math.pi * (t - epoch) / S / (365.25 * 86400)
        sun = np.array([math.cos(ang), math.sin(ang) * 0.917, math.sin(ang) * 0.398])
        proj = r @ sun
        lit = 0.0 if (proj < 0 and np.linalg.norm(r - proj * sun) < 6378e3) else 1.0
        inbox.append(IlluminationMsg(t, lit, tuple(sun), (0.0, 0.0, 1.0)))
        # --- ground
        urgent = False
        arc_a.append(cha.a_m)
        if t >= next_contact:
            noisy = {}
            for name, s in (("target", tgt), ("chaser", cha)):
                vals = [s.a_m, s.ex, s.ey, s.i_rad, s.raan_rad, s.u_rad]
                if name == "chaser":   # the ground fits the whole arc: a firing inside it blurs a
                    vals[0] = float(np.mean(arc_a))
                vals = [x + rng.normal(0, sg) for x, sg in zip(vals, SIGMA)]
                noisy[name] = {"epoch_t_s": (t - epoch) / S, **dict(zip(("a_m", "ex", "ey", "i_rad", "raan_rad", "u_rad"), vals)),
                               "sigma": dict(zip(("a_m", "ex", "ey", "i_rad", "raan_rad", "u_rad"), SIGMA))}
            for name in noisy:
                noisy[name]["n_fixes"] = len(arc_a)
            arc_a = []
            pending_uplinks.append((t + 600 * S, noisy))
            next_contact = t + int(rng.uniform(155, 195) * 60 * S)
        for (tu, pl) in list(pending_uplinks):
            if tu <= t:
                seq += 1
                inbox.append(UplinkFrameMsg(t, seq, json.dumps(pl).encode().hex()))
                pending_uplinks.remove((tu, pl))
                urgent = True
        if any(isinstance(m, ThrusterEventMsg) for m in inbox):
            urgent = True
        # --- relative truth log
        if (t - epoch) % (600 * S) == 0:
            rel_log.append((t, *rel_rsw(tgt, cha)))
        # --- flight
        if urgent or (wake is not None and t >= wake):
            for m in sorted(inbox, key=lambda m: m.t_ns):
                fc.on_message(m)
            inbox = []
            outs = fc.update(t)
            n_updates += 1
            for m in outs:
                if isinstance(m, ThrustCommandMsg):
                    cmds.append(m)
                    if verbose > 1:
                        print(f"    day {(m.start_ns - epoch) / 86400e9:7.3f} {m.block:7s} {m.sign:+d}{m.axis} "
                              f"{(m.stop_ns - m.start_ns) / S:4.0f} s")
                elif isinstance(m, PhaseChangeMsg):
                    phases.append(m)
                    if verbose:
                        print(f"  day {(m.t_ns - epoch) / 86400e9:7.2f}  {m.from_phase} -> {m.to_phase}: {m.reason}")
                elif isinstance(m, FlightTelemetryMsg):
                    soc.append(m.soc)
                elif isinstance(m, EventMsg):
                    events.append(m)
                    if verbose > 1 and m.event_id != "burn_executed":
                        print(f"    day {(m.t_ns - epoch) / 86400e9:7.3f} event {m.event_id}: {m.text}")
            wake = fc.next_wakeup_ns()
        if len(inbox) > 2000:
            for m in sorted(inbox, key=lambda m: m.t_ns):
                fc.on_message(m)
            inbox = []
    wall = time.perf_counter() - wall0
    return _summary(epoch, phases, burns_done, soc, rel_log, events, wall, n_updates, fc)


def _summary(epoch, phases, burns, soc, rel_log, events, wall, n_updates, fc) -> dict:
    day = 86400e9
    ends = {p.from_phase: (p.t_ns - epoch) / day for p in phases}
    starts = {p.to_phase: (p.t_ns - epoch) / day for p in phases}
    phase_at = lambda t: max((p for p in phases if p.t_ns <= t), key=lambda p: p.t_ns, default=None)
    dv_by = {}
    for b in burns:
        p = phase_at(b[0])
        name = p.to_phase if p else "commissioning"
        dv_by[name] = dv_by.get(name, 0.0) + b[4]
    out = {"phase_end_days": ends, "dv_by_phase_mps": dv_by, "total_dv_mps": sum(b[4] for b in burns),
           "n_burns": len(burns), "max_burn_s": max(((b[1] - b[0]) / 1e9 for b in burns), default=0),
           "min_gap_between_burns_s": min(((b2[0] - b1[1]) / 1e9 for b1, b2 in zip(burns, burns[1:])), default=None),
           "min_soc": min(soc) if soc else None, "min_soc_battery": fc.battery.min_soc_seen,
           "wall_s": wall, "updates": n_updates,
           "events": sorted({e.event_id for e in events})}
    if "raan" in starts and "ellipse_setup" in ends:
        out["rpo_days"] = ends["ellipse_setup"] - starts["raan"]
    out["ellipse_established"] = "circumnavigation" in starts
    if "circumnavigation" in starts:
        t0 = epoch + starts["circumnavigation"] * day
        w = np.array([r[1:] for r in rel_log if t0 <= r[0] <= t0 + 3 * day])
        if len(w):
            out["ellipse_km"] = dict(zip(("radial", "along_track", "cross_track"), (np.ptp(w, axis=0) / 1e3).round(2)))
            out["ellipse_centre_km"] = dict(zip(("radial", "along_track", "cross_track"), (w.mean(axis=0) / 1e3).round(2)))
            out["min_rw_separation_first3d_km"] = float(np.min(np.hypot(w[:, 0], w[:, 2])) / 1e3)
    if "approach" in ends:
        t0 = epoch + ends["approach"] * day
        w = np.array([r[1:] for r in rel_log if r[0] >= t0])
        if len(w):
            out["min_rw_separation_km"] = float(np.min(np.hypot(w[:, 0], w[:, 2])) / 1e3)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--days", type=float)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--scenario")
    ap.add_argument("-v", action="count", default=1)
    ap.add_argument("--set", action="append", default=[], help="key=value override (dotted, YAML value)")
    a = ap.parse_args()
    import yaml

    ov = {k: yaml.safe_load(v) for k, v in (s.split("=", 1) for s in a.set)}
    res = run(a.days, a.seed, a.scenario, ov, verbose=a.v)
    print(json.dumps(res, indent=1, default=float))


if __name__ == "__main__":
    main()
