"""GNSS receivers of the two spacecraft: navigation fixes from the truth.

Measurement model: a fix at ``t`` is the truth state plus independent white Gaussian noise,
``r_meas = r + sigma_pos_m n_r``, ``v_meas = v + sigma_vel_m_s n_v`` with ``n_r, n_v ~ N(0, I3)``
per axis, in GCRF (m, m/s), no bias, no correlation in time; the message carries the two
sigmas. Fixes come on the grid ``epoch + k rate_s``; inside an outage window of a spacecraft
(``[start, end)``, ``spacecraft: target | chaser | both``) it gives none.

Randomness: one generator per spacecraft (spawned from the run seed by the composition); the
noise of a batch is drawn in one call, six normals per fix in time order (3 position, then 3
velocity), so the numbers depend only on the seed and the fix grid, never on how the run was
split into grants. The truth simulator saves and restores :meth:`GnssReceivers.rng_states`
at its rollback points, so a re-integrated segment draws the same noise for the same fix.

Outliers (issue 11, ``interfaces.faults.GnssOutliers``): with ``probability`` a fix's
position is off by ``error_m`` in a uniformly random direction, on top of the noise. Whether
and which way come from counter streams of (run seed, fix index on the grid), not from the
receivers' generators: a nominal run draws exactly the same noise, and the same fixes are
outliers however the run is split or rolled back.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from interfaces.messages import GnssFixMsg
from interfaces.timeutil import NS_PER_DAY, NS_PER_S

if TYPE_CHECKING:
    from interfaces.scenario_config import Gnss


class GnssReceivers:
    """Fixes of every spacecraft with a generator in ``rngs``.

    Parameters
    ----------
    rate_s : float
        Fix interval (s), grid from ``epoch_ns``.
    sigma_pos_m, sigma_vel_m_s : float
        1-sigma noise per axis (m, m/s).
    outages : list of (start_ns, end_ns, spacecraft)
        No fix for ``start_ns <= t < end_ns`` (UTC ns); spacecraft ``"both"`` means either.
    rngs : dict of numpy.random.Generator
        One generator per spacecraft name.
    """

    def __init__(self, rate_s: float, sigma_pos_m: float, sigma_vel_m_s: float,
                 outages: list[tuple[int, int, str]], rngs: dict[str, np.random.Generator],
                 epoch_ns: int = 0, plan=None) -> None:
        self.step_ns = round(rate_s * NS_PER_S)
        self.sigma_r, self.sigma_v = sigma_pos_m, sigma_vel_m_s
        self.outages = list(outages)
        self.rng = rngs
        self.epoch_ns = epoch_ns
        self.plan = plan   # interfaces.faults.RunPlan (None: nominal): its GnssOutliers faults
        #: (index of the fault in the plan, fault): the index names the fault's counter streams
        self.outliers = [] if plan is None else [
            (k, f) for k, f in enumerate(plan.faults.faults) if type(f).__name__ == "GnssOutliers"]

    @classmethod
    def from_scenario(cls, gnss: "Gnss", epoch_ns: int, rngs: dict[str, np.random.Generator],
                      plan=None) -> "GnssReceivers":
        """From the scenario's typed ``gnss`` section (``rate_s``, ``sigma_pos_m``, ``sigma_vel_m_s``,
        ``outages: [{start_days, end_days, spacecraft}]``, days from ``epoch_ns``) and the run's
        fault plan (``plan``, None: nominal)."""
        outages = [(epoch_ns + round(o.start_days * NS_PER_DAY), epoch_ns + round(o.end_days * NS_PER_DAY),
                    o.spacecraft) for o in gnss.outages]
        return cls(gnss.rate_s, gnss.sigma_pos_m, gnss.sigma_vel_m_s, outages, rngs, epoch_ns, plan)

    def in_outage(self, t_ns: int, name: str) -> bool:
        return any(a <= t_ns < b and who in (name, "both") for a, b, who in self.outages)

    def measure(self, name: str, times: list[int], states: np.ndarray) -> list[tuple[int, GnssFixMsg]]:
        """Fixes of ``name`` at ``times`` (UTC ns, on the fix grid) from truth ``states``
        (shape (len(times), >= 6): r (m), v (m/s), GCRF): ``(index into times, fix)`` for each
        time outside an outage, in time order."""
        if self.outages:
            keep = [j for j, t in enumerate(times) if not self.in_outage(t, name)]
            y = states[keep]
        else:
            keep = range(len(times))
            y = states
        if not keep:
            return []
        nr = self.rng[name].normal(0.0, 1.0, (len(keep), 6))
        r = y[:, :3] + self.sigma_r * nr[:, :3]
        if self.outliers:
            r = self._add_outliers(name, [times[j] for j in keep], r)
        v = y[:, 3:6] + self.sigma_v * nr[:, 3:]
        sr, sv = self.sigma_r, self.sigma_v
        return [(j, GnssFixMsg(times[j], name, tuple(ri), tuple(vi), sr, sv))
                for j, ri, vi in zip(keep, r.tolist(), v.tolist())]

    def _add_outliers(self, name: str, times: list[int], r: np.ndarray) -> np.ndarray:
        """Outliers of ``name``'s fixes at ``times`` (positions ``r``, m, GCRF): a hit (counter
        uniform of the fix index < ``probability``) moves the fix by ``error_m`` along a unit
        vector from three counter normals (isotropic)."""
        from interfaces import faults as F

        idx = (np.asarray(times, dtype=np.int64) - self.epoch_ns) // self.step_ns
        sc = ("target", "chaser").index(name)
        for k, f in self.outliers:
            if f.spacecraft not in (name, "both"):
                continue
            base = F.outlier_stream(k, sc)
            hit = F.counter_uniform(self.plan.seed, base, idx) < f.probability
            if hit.any():
                d = np.stack([F.counter_normal(self.plan.seed, base + j, idx[hit]) for j in (1, 2, 3)], axis=1)
                r = r.copy()
                r[hit] += f.error_m * d / np.linalg.norm(d, axis=1)[:, None]
        return r

    def rng_states(self) -> dict:
        """The generators' states (a rollback point)."""
        return {n: g.bit_generator.state for n, g in self.rng.items()}

    def restore_rng_states(self, states: dict) -> None:
        for n, s in states.items():
            self.rng[n].bit_generator.state = s
