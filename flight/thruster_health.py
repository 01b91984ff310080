"""Thruster health: did each firing change the orbit as planned? (issue 11)

Two independent witnesses judge every firing:

1. **The thruster's own report** (``ThrusterEventMsg`` 'stopped', ``dv_m_s``): the ratio
   ``rho = dv_reported / dv_planned`` with ``dv_planned = F / m * T_commanded``. A firing
   reported with ``rho < INEFFECTIVE_ETA`` is ineffective at once (the controller books it as
   what it delivered: nothing, or a short arc). A thruster controller that believes it fired
   (a stuck valve it cannot see) reports the commanded delta-v, so this witness can be wrong.
2. **The orbit**, independent of the thruster: the first uplinked chaser estimate whose
   fit arc starts after the firing (:attr:`flight.onboard_state.OnboardState.innovation`)
   is compared with the onboard prediction, which contains the firing as booked.

Physics of the orbit witness
----------------------------
A firing booked with the constant RSW acceleration ``f`` over ``[t1, t2]`` changes the mean
elements by the finite-arc, near-circular Gauss variational equations
(:func:`flight.orbit.burn_effect`; D'Amico & Montenbruck 2006, eq. 5): along-track
``da = 2 f T / n`` and ``|d(ex, ey)| = (2 f T / v) sinc(nT/2)``; cross-track
``|d(i, sin i Omega)| = (f T / v) sinc(nT/2)``; radial ``|d(ex, ey)| = (f T / v) sinc(nT/2)``.
The *planned change* of one firing at a later time ``t`` is the difference of the onboard
state propagated (J2 secular, :func:`flight.orbit.propagate`) with and without it,
written in metres so that every component weighs like a relative-orbit amplitude::

    z = (da, a dex, a dey, a di, a sin(i) dOmega)        (m)

(the along-track position is left out: it integrates da over time and is the noisiest
element). If firing ``k`` really delivered the fraction ``eta_k`` of its booked
acceleration, the measured relative elements differ from the prediction by the innovation

    I = sum_k (eta_k - 1) P_k + noise,

``P_k`` its planned change (m) at the estimate's epoch. Weighted least squares over the
firings since the last clean estimate gives ``eta_k`` and its 1-sigma
(:func:`estimate_efficiency`); firings whose changes are parallel (the firings of one
series) are judged together with one common ``eta``: of such a group of ``k`` firings,
``floor((1 - eta) k + INEFFECTIVE_ETA)`` count as ineffective (one of two when ``eta`` is
0.5; the latest ones, since which cannot be told), the same rule as ``eta < INEFFECTIVE_ETA``
for one firing. A firing is *checkable* when its
change is above the estimation noise: ``|P| >= MIN_CHECK_M`` and ``sigma_eta <=
ETA_SIGMA_MAX`` (the ground's mean a has a 1-sigma of ~5-10 m, ``ground.estimation``;
``MODEL_SIGMA_M`` is added per component for the mean theory and the unmodelled
differential drag over the hours in between). ``eta < INEFFECTIVE_ETA`` is an ineffective
firing (event ``burn_ineffective``).

Suspect, probe, recover
-----------------------
After ``suspect_after`` consecutive ineffective firings (either witness) the thruster is
*suspect* (event ``thruster_suspect``, error): no firing is planned. After a back-off
(``PROBE_BACKOFF_S``, doubling after each failed probe up to ``PROBE_BACKOFF_MAX_S``) one
*probe* firing is allowed (whatever the guidance wants next); nothing else fires until its
verdict. An effective probe (orbit-checked, or reported effective when too small to check)
is ``thruster_recovered``: planning resumes. A stuck-off thruster recovers on its first probe
after the fault; a lost one costs one probe per back-off instead of a firing per orbit.

The module is a plain object with no clock: times are the ``t_ns`` passed in; events are
collected in :attr:`ThrusterHealth.events` for the controller to send.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flight.orbit import MeanState, propagate
from interfaces.astro.elements import wrap_pi_one
from interfaces.messages import EventMsg

#: A firing that delivered less than this fraction of its planned change is ineffective
#: (below the 0.5 of a firing cut to half its time, so a cut-short firing stays "effective":
#: it did what it reported and the closed loop plans the rest).
INEFFECTIVE_ETA = 0.4
#: A reported delta-v below this fraction of the planned one is "no effect": nothing is booked.
NO_EFFECT_FRACTION = 0.02
#: A reported delta-v below this fraction of the planned one is a short firing (warning event).
SHORT_FRACTION = 0.9
#: Consecutive ineffective firings that make the thruster suspect.
SUSPECT_AFTER = 3
#: First back-off before a probe firing (s), doubled after each failed probe up to the max.
PROBE_BACKOFF_S = 86400.0
PROBE_BACKOFF_MAX_S = 8 * 86400.0
#: Smallest planned change (m, norm of z) the orbit check judges.
MIN_CHECK_M = 200.0
#: Largest 1-sigma of an efficiency estimate that still gives a verdict.
ETA_SIGMA_MAX = 0.15
#: Model noise added per component of z (m): mean-theory and unmodelled differential forces.
MODEL_SIGMA_M = 25.0


def element_change_m(with_: MeanState, without: MeanState) -> np.ndarray:
    """``z = (da, a dex, a dey, a di, a sin(i) dOmega)`` (m) of ``with_ - without`` at one epoch."""
    a = without.a_m
    return np.array([with_.a_m - without.a_m, a * (with_.ex - without.ex), a * (with_.ey - without.ey),
                     a * (with_.i_rad - without.i_rad),
                     a * math.sin(without.i_rad) * wrap_pi_one(with_.raan_rad - without.raan_rad)])


def relative_change_m(d_rel: tuple, a_m: float, i_rad: float) -> np.ndarray:
    """``z`` (m) of a relative-element difference ``(da, dex, dey, di, dOmega, du)`` (SI, rad)."""
    return np.array([d_rel[0], a_m * d_rel[1], a_m * d_rel[2], a_m * d_rel[3],
                     a_m * math.sin(i_rad) * wrap_pi_one(d_rel[4])])


def sigma_m(sigma: tuple, a_m: float, i_rad: float) -> np.ndarray:
    """1-sigma of ``z`` (m) from an element 1-sigma ``(a, ex, ey, i, raan, u)`` (SI, rad)."""
    return np.abs(relative_change_m(tuple(sigma), a_m, i_rad))


@dataclass(frozen=True, slots=True)
class BookedFiring:
    """A firing as the onboard state booked it: the chaser's mean state at its stop, with
    and without it (J2-propagated to any later epoch gives its planned change)."""

    burn_id: int
    start_ns: int
    stop_ns: int
    with_burn: MeanState
    without_burn: MeanState

    def planned_change_m(self, t_ns: int) -> np.ndarray:
        """Planned change ``z`` (m) at ``t_ns`` (>= stop): both states propagated to ``t_ns``."""
        return element_change_m(propagate(self.with_burn, t_ns), propagate(self.without_burn, t_ns))


def estimate_efficiency(innovation_m: np.ndarray, planned_m: np.ndarray, sigma_z_m: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Efficiencies of K firings from one innovation (weighted least squares, grouped).

    Model ``I = sum_k P_k (eta_k - 1) + noise`` with ``P`` (5 x K) the planned changes (m),
    ``I`` (5) the measured-minus-predicted relative elements (m) and independent noise
    ``sigma_z_m`` (5, m). Firings whose changes are nearly parallel cannot be told apart
    (the firings of one series): while some estimate's 1-sigma exceeds ``ETA_SIGMA_MAX``,
    the two groups with the most parallel (weighted) changes are merged and share one
    ``eta``. Returns ``(eta, sigma_eta, group)`` per firing, ``group[k]`` the index of the
    group firing ``k`` is judged in (equal indices: one common value).
    """
    P = np.asarray(planned_m, dtype=float).reshape(5, -1)
    w = 1.0 / np.asarray(sigma_z_m, dtype=float)
    Aw = P * w[:, None]
    Iw = np.asarray(innovation_m, dtype=float) * w
    groups = [[k] for k in range(P.shape[1])]
    while True:
        G = np.column_stack([Aw[:, g].sum(axis=1) for g in groups])
        gram = G.T @ G
        if np.linalg.cond(gram) < 1e10:
            cov = np.linalg.inv(gram)
            x = cov @ (G.T @ Iw)
            sig = np.sqrt(np.maximum(np.diag(cov), 0.0))
            if len(groups) == 1 or np.all(sig <= ETA_SIGMA_MAX):
                break
        elif len(groups) == 1:
            x, sig = np.zeros(1), np.full(1, math.inf)
            break
        norms = np.linalg.norm(G, axis=0)
        norms[norms == 0.0] = 1.0
        cos = np.abs(gram / np.outer(norms, norms))
        np.fill_diagonal(cos, -1.0)
        i, j = sorted(np.unravel_index(int(np.argmax(cos)), cos.shape))
        groups[i] = groups[i] + groups.pop(j)
    eta = np.empty(P.shape[1])
    s_eta = np.empty(P.shape[1])
    label = [0] * P.shape[1]
    for n, g in enumerate(groups):
        for k in g:
            eta[k], s_eta[k], label[k] = 1.0 + x[n], sig[n], n
    return eta, s_eta, label


class ThrusterHealth:
    """Judges firings (thruster report, orbit), counts ineffective ones, and decides when a
    suspect thruster may fire a probe (module docstring).

    "Consecutive" is in firing order: a late orbit verdict on an older firing does not
    break the run of newer ineffective ones."""

    def __init__(self, suspect_after: int = SUSPECT_AFTER, backoff_s: float = PROBE_BACKOFF_S,
                 backoff_max_s: float = PROBE_BACKOFF_MAX_S) -> None:
        self.suspect_after = int(suspect_after)
        self.backoff0_s = backoff_s
        self.backoff_max_s = backoff_max_s
        self.backoff_s = backoff_s
        self.suspect = False
        self.probe_ns: int | None = None       # earliest probe firing while suspect
        self.probe_burn: int | None = None     # the probe in flight (commanded, no verdict yet)
        self.n_ineffective = 0
        self.n_checked = 0
        self.pending: list[BookedFiring] = []  # booked, not yet judged by the orbit
        self.reported: dict[int, float] = {}   # burn id -> reported ratio, until judged
        self.verdicts: dict[int, bool] = {}    # burn id -> effective (the recent ones)
        self.events: list = []

    # ------------------------------------------------------------------ queries
    @property
    def consecutive(self) -> int:
        """Ineffective firings at the end of the judged ones, in firing order."""
        n = 0
        for bid in sorted(self.verdicts, reverse=True):
            if self.verdicts[bid]:
                break
            n += 1
        return n

    def may_plan(self, t_ns: int) -> bool:
        """A firing may be planned now: healthy, or suspect with a probe due and none in flight."""
        if not self.suspect:
            return True
        return self.probe_burn is None and self.probe_ns is not None and t_ns >= self.probe_ns

    def wake_ns(self) -> int | None:
        """When planning may resume (the probe time while suspect), else None."""
        return self.probe_ns if self.suspect and self.probe_burn is None else None

    def drain_events(self) -> list:
        out, self.events = self.events, []
        return out

    # ------------------------------------------------------------------ inputs
    def on_commanded(self, burn_id: int, t_ns: int) -> None:
        """A firing was commanded: while suspect it is the probe."""
        if self.suspect:
            self.probe_burn = burn_id
            self.events.append(EventMsg(t_ns, "flight", "warning", "thruster_probe",
                                        f"burn {burn_id}: probe firing of the suspect thruster"))

    def on_refused(self, burn_id: int) -> None:
        """The thruster refused a firing, or flight withdrew it: such a probe is no verdict (the next may go)."""
        if self.probe_burn == burn_id:
            self.probe_burn = None

    def on_report(self, t_ns: int, burn_id: int, ratio: float, booked: BookedFiring | None) -> None:
        """The thruster reported a firing's end: ``ratio`` = reported / planned delta-v.

        ``booked`` is what the onboard state booked (None if nothing: no effect reported);
        it waits for the orbit's verdict unless the report already says ineffective.
        """
        if ratio < INEFFECTIVE_ETA or booked is None:
            self._verdict(t_ns, burn_id, False, f"thruster reports {ratio:.0%} of the planned delta-v")
            return
        self.pending.append(booked)
        self.reported[burn_id] = ratio

    def on_innovation(self, t_ns: int, epoch_ns: int, d_rel: tuple, a_m: float, i_rad: float,
                      sigma_rel: tuple) -> None:
        """A clean uplinked chaser estimate at ``epoch_ns``: ``d_rel`` = measured - predicted
        relative elements ``(da, dex, dey, di, dOmega, du)``; ``sigma_rel`` their 1-sigma.

        Judges every pending firing that stopped before the epoch (those whose planned
        change is below ``MIN_CHECK_M`` keep the thruster's report as verdict); the onboard
        state then takes the measurement in full (the first clean estimate after a firing),
        so none is judged twice."""
        due = [b for b in self.pending if b.stop_ns <= epoch_ns]
        if not due:
            return
        self.pending = [b for b in self.pending if b.stop_ns > epoch_ns]
        P = np.column_stack([b.planned_change_m(epoch_ns) for b in due])
        big = [k for k in range(len(due)) if np.linalg.norm(P[:, k]) >= MIN_CHECK_M]
        eta = s_eta = group = None
        if big:
            sig = np.hypot(sigma_m(sigma_rel, a_m, i_rad), MODEL_SIGMA_M)
            eta, s_eta, group = estimate_efficiency(relative_change_m(d_rel, a_m, i_rad), P[:, big], sig)
        bad = set()
        if big:     # a group's common eta: floor((1 - eta) k + INEFFECTIVE_ETA) of its k firings did not fly
            for g in set(group):
                members = [m for m in range(len(big)) if group[m] == g]
                n_bad = min(len(members), max(0, math.floor((1.0 - eta[members[0]]) * len(members) + INEFFECTIVE_ETA)))
                bad |= set(members[len(members) - n_bad:])      # which ones cannot be told: the latest
        for k, b in enumerate(due):
            ratio = self.reported.pop(b.burn_id, 1.0)
            if k not in big or not s_eta[big.index(k)] <= ETA_SIGMA_MAX:
                self.events.append(EventMsg(t_ns, "flight", "info", "burn_unchecked",
                                            f"burn {b.burn_id}: planned change {np.linalg.norm(P[:, k]):.0f} m, "
                                            f"too small to check against the estimation noise"))
                self._verdict(t_ns, b.burn_id, ratio >= INEFFECTIVE_ETA, "reported effective, too small to check",
                              verified=False)
                continue
            j = big.index(k)
            mates = [due[big[m]].burn_id for m in range(len(big)) if group[m] == group[j] and m != j]
            size = np.linalg.norm(P[:, [big[m] for m in range(len(big)) if group[m] == group[j]]].sum(axis=1))
            how = (f"orbit: eta {eta[j]:.2f} +- {s_eta[j]:.2f} of a planned change of {size:.0f} m"
                   + (f" (one eta with burn(s) {', '.join(map(str, mates))})" if mates else ""))
            self.n_checked += 1
            ok = j not in bad
            if ok:
                self.events.append(EventMsg(t_ns, "flight", "info", "burn_checked", f"burn {b.burn_id}: {how}"))
            self._verdict(t_ns, b.burn_id, ok, how)

    # ------------------------------------------------------------------ logic
    def _verdict(self, t_ns: int, burn_id: int, effective: bool, how: str, verified: bool = True) -> None:
        self.verdicts[burn_id] = effective
        for old in sorted(self.verdicts)[:-4 * self.suspect_after]:
            del self.verdicts[old]
        if effective:
            if self.suspect and burn_id == self.probe_burn:
                self.suspect, self.probe_burn, self.probe_ns = False, None, None
                if verified:
                    self.backoff_s = self.backoff0_s
                self.events.append(EventMsg(t_ns, "flight", "info", "thruster_recovered",
                                            f"burn {burn_id}: probe effective ({how}): firing resumes"))
            return
        self.n_ineffective += 1
        run = self.consecutive
        self.events.append(EventMsg(t_ns, "flight", "warning", "burn_ineffective",
                                    f"burn {burn_id}: ineffective ({how}); {run} in a row"))
        if self.suspect:
            if burn_id == self.probe_burn:
                self.probe_burn = None
                self.probe_ns = t_ns + int(self.backoff_s * 1e9)
                self.events.append(EventMsg(t_ns, "flight", "warning", "thruster_probe_failed",
                                            f"burn {burn_id}: probe ineffective; next probe in "
                                            f"{self.backoff_s / 86400:.1f} d"))
                self.backoff_s = min(2.0 * self.backoff_s, self.backoff_max_s)
            return
        if run >= self.suspect_after:
            self.suspect = True
            self.probe_burn = None
            self.probe_ns = t_ns + int(self.backoff_s * 1e9)
            self.events.append(EventMsg(t_ns, "flight", "error", "thruster_suspect",
                                        f"{run} ineffective firings in a row: thruster suspect, "
                                        f"firing stopped; probe in {self.backoff_s / 86400:.1f} d"))
            self.backoff_s = min(2.0 * self.backoff_s, self.backoff_max_s)
