"""What the chaser's thruster really does with an accepted firing (issue 11 fault injection).

A pure function of the command, the run plan and the run seed: level bias and per-firing
noise, Isp error, pointing error (per run and per firing), misfire, cut short, stuck off,
degraded level, permanent loss (``interfaces.faults``). The flight software never sees
these numbers; it sees the thruster's events (started/stopped with the delta-v the truth
integration produced) and its own navigation. A misfire, stuck-off or lost thruster with
``reports: commanded`` tells the flight software it fired as commanded
(:attr:`Execution.report_commanded`: the 'stopped' event carries ``F / m T``, the commanded
delta-v): a valve or heater fault its controller cannot see, so only the orbit tells.

Pointing: the commanded direction is ``sign e_axis`` of the chaser's RSW frame; the error
is a small rotation with components (x1, x2) (rad) along the two other RSW axes in cyclic
order (R: S, W; S: W, R; W: R, S), x = theta_b (cos phi_b, sin phi_b) + sigma_p (n1, n2);
the direction is ``cos|x| e_c + sin|x| x/|x|``, a unit vector.
"""
from __future__ import annotations

import dataclasses
import math

from interfaces import faults as F
from interfaces.messages import ThrustCommandMsg

AXES = {"R": 0, "S": 1, "W": 2}


@dataclasses.dataclass(frozen=True)
class Execution:
    """The truth of one accepted firing."""

    thrust_n: float
    isp_s: float
    stop_ns: int
    direction_rsw: tuple[float, float, float] | None
    notes: tuple[str, ...]       # the faults that acted on it (one event each)
    report_commanded: bool = False   # the thruster reports the commanded delta-v, not the real one


class ThrusterTruth:
    """Maps accepted commands to what the thruster delivers."""

    def __init__(self, plan: F.RunPlan | None, epoch_ns: int, isp_s: float) -> None:
        self.plan = plan
        self.epoch_ns = epoch_ns
        self.isp_s = isp_s
        if plan is None:
            self.active = False
            return
        th = plan.thruster
        self.bias = th["thruster.level_bias_fraction"]
        self.isp_true_s = isp_s * (1.0 + th["thruster.isp_bias_fraction"])
        b = math.radians(th["thruster.pointing_bias_deg"])
        c = math.radians(th[F.POINTING_CLOCK_KEY])
        self.tilt_bias = (b * math.cos(c), b * math.sin(c))
        self.sigma_level = plan.dispersions.firing_sigma("thruster.level_sigma_fraction")
        self.sigma_point = math.radians(plan.dispersions.firing_sigma("thruster.pointing_sigma_deg"))
        fp = plan.faults
        self.misfires = fp.of(F.Misfire)
        self.cuts = fp.of(F.CutShort)
        self.degraded = fp.of(F.Degraded)
        self.off = ([(*F.window_ns(epoch_ns, f.start_days, f.end_days), f.reports) for f in fp.of(F.StuckOff)]
                    + [(F.window_ns(epoch_ns, f.start_days, 0.0)[0], 2**62, f.reports) for f in fp.of(F.ThrusterLoss)])
        self.active = bool(fp.of(*F.THRUSTER_FAULTS)) or any(
            v != 0.0 for v in (self.bias, th["thruster.isp_bias_fraction"], b, self.sigma_level, self.sigma_point))

    def execute(self, cmd: ThrustCommandMsg) -> Execution:
        if not self.active:
            return Execution(cmd.thrust_n, self.isp_s, cmd.stop_ns, None, ())
        seed, k = self.plan.seed, cmd.burn_id
        notes = []
        level = cmd.thrust_n * (1.0 + self.bias)
        if self.sigma_level:
            level *= 1.0 + self.sigma_level * float(F.counter_normal(seed, F.STREAM_LEVEL, k))
        for f in self.degraded:
            if cmd.start_ns >= F.window_ns(self.epoch_ns, f.start_days, 0.0)[0]:
                level *= f.level_fraction
                notes.append(f"degraded: level {f.level_fraction:.2f} of the commanded thrust")
        stop = cmd.stop_ns
        commanded = False
        for f in self.cuts:
            if k in f.burns or (f.probability and float(F.counter_uniform(seed, F.STREAM_CUT, k)) < f.probability):
                stop = cmd.start_ns + max(1, round((cmd.stop_ns - cmd.start_ns) * f.fraction))
                notes.append(f"cut short: stops after {(stop - cmd.start_ns) / 1e9:.0f} s of "
                             f"{(cmd.stop_ns - cmd.start_ns) / 1e9:.0f} s")
        for f in self.misfires:
            if k in f.burns or (f.probability and float(F.counter_uniform(seed, F.STREAM_MISFIRE, k)) < f.probability):
                level = 0.0
                commanded = commanded or f.reports == "commanded"
                notes.append("misfire: accepted, not executed" + _told(f.reports))
        for a, b, reports in self.off:
            if a <= cmd.start_ns < b:
                level = 0.0
                commanded = commanded or reports == "commanded"
                notes.append("thruster off (stuck off or lost): no thrust" + _told(reports))
            elif cmd.start_ns < a < stop:
                stop = a
                notes.append(f"thruster off (stuck off or lost) {(a - cmd.start_ns) / 1e9:.0f} s into the firing")
        level = max(0.0, level)
        x1, x2 = self.tilt_bias
        if self.sigma_point:
            x1 += self.sigma_point * float(F.counter_normal(seed, F.STREAM_POINT_CONE, k))
            x2 += self.sigma_point * float(F.counter_normal(seed, F.STREAM_POINT_CLOCK, k))
        direction = None
        ang = math.hypot(x1, x2)
        if ang > 0.0:
            ax = AXES[cmd.axis]
            d = [0.0, 0.0, 0.0]
            d[ax] = cmd.sign * math.cos(ang)
            d[(ax + 1) % 3] += math.sin(ang) * x1 / ang
            d[(ax + 2) % 3] += math.sin(ang) * x2 / ang
            n = math.sqrt(sum(c * c for c in d))
            direction = (d[0] / n, d[1] / n, d[2] / n)
        return Execution(level, self.isp_true_s, stop, direction, tuple(notes), commanded)


def _told(reports: str) -> str:
    return "; reports the commanded delta-v" if reports == "commanded" else ""
