"""Ellipse keeping in circumnavigation, with the collision-risk guard.

Geometry (D'Amico & Montenbruck 2006, relative e/i vectors; numbers in
``/work/shared/notes/mission-physics.md``): with ``de = (dex, dey)`` at phase ``theta_e`` and
``di = (Delta i, sin i Delta Omega)`` at ``theta_i``, the mean relative motion is
``R = Delta a - a|de| cos(u - theta_e)``, ``T = a dlambda + 2a|de| sin(u - theta_e)``,
``N = a|di| sin(u - theta_i)``, so the smallest radial-cross-track separation over an orbit
depends on the e/i angle ``phi = theta_e - theta_i`` only (:func:`rw_min_separation_m`):
2.42 km parallel, 1.0 km at 64 deg, 0 at 90 deg for this ellipse. Differential J2 turns the
e-vector at argp_dot (+8.8 deg/day) and the i-vector more slowly the same way, so ``phi``
grows about 6-8 deg/day.

Strategy (chosen by measuring, see flight/README.md): a deadband on ``phi``. Free drift
while the predicted separation stays above ``min_rw_separation_km`` (less a margin for the
hours a reset takes); then the *i-vector* is turned ahead of the e-vector to the other
edge of the deadband (cross-track firings, v|di| per radian: the cheaper vector to turn,
3.79 m/s/rad for the e-vector against 2.65 for the i-vector here) and restored to the
desired magnitude, so the cross-track size stays. Between resets the along-track centre
is kept within ``centre_tol_km`` by a short along-track transfer (Delta a offset, coast,
back to the drift-free Delta a, which changes when Delta i does), and Delta a trimmed when
off by more than ``da_tol_m``.

Guard: before each planning step the range is predicted from the onboard mean elements over
``guard_horizon_days`` (the linear map above at 30-min nodes, 5-deg steps in u). Below
``guard_min_range_km`` the planned sequence stops, an event is raised and the avoidance step
is a Delta a offset that drifts the chaser away along-track at ``avoid_drift_km_per_day`` (or
nothing if Delta a is already there: hold). Keeping resumes, with an event, once the
predicted minimum is back above :data:`GUARD_CLEAR_FACTOR` times the threshold.
"""
from __future__ import annotations

import enum
import math

import numpy as np

from flight.blocks import i_cor, u_cor
from flight.blocks.common import BurnIntent, along_track_seconds_for_da, along_track_seconds_for_de, along_track_step
from flight.guidance.base import GuidanceContext, PhaseGuidance, Sizing
from flight.guidance.config import KeepingConfig, ResetVector
from flight.guidance.setup import E_COR_MAX_OFFSET_M
from flight.onboard_state import OnboardState
from flight.orbit import mean_motion, secular_rates, wrap_pi
from flight.phases import Phase
from flight.targets import Relative
from interfaces.messages import EventMsg
from interfaces.timeutil import NS_PER_S

#: Keeping resumes once the predicted minimum range is this many times the guard threshold.
GUARD_CLEAR_FACTOR = 2.0
#: Guard prediction: relative elements every this many seconds, positions every 5 deg of u.
GUARD_NODE_S = 1800.0
GUARD_U_STEPS = 72
#: The guard's grid minimum is computed only when its lower bound
#: (:func:`min_range_lower_bound_m`) is not above the threshold by this much (m; both are
#: rounded far below a millimetre).
GUARD_BOUND_MARGIN_M = 1.0
#: Smallest deadband half-angle (rad): below it the resets would follow each other.
MIN_DEADBAND_RAD = math.radians(10.0)


class KeepStep(enum.Enum):
    COAST = "coast"          # inside the deadband: centre and Delta a only
    I_RESET = "i_reset"      # turning the i-vector to the other edge of the deadband
    E_RESET = "e_reset"      # turning the e-vector back instead (reset_vector: e; costlier)
    AVOID = "avoid"          # collision-risk guard active


def rw_min_separation_m(a_de_m: float, a_di_m: float, phi_rad: float) -> float:
    """Smallest radial-cross-track separation (m) over an orbit of the ellipse with
    ``a|de|``, ``a|di|`` (m) at e/i angle ``phi_rad``:
    ``sqrt(2) de di |cos phi| / sqrt(de^2 + di^2 + |de + di| |de - di|)`` (vectors in the sums)."""
    c = math.cos(phi_rad)
    s2 = a_de_m * a_de_m + a_di_m * a_di_m
    plus = math.sqrt(max(0.0, s2 + 2.0 * a_de_m * a_di_m * c))
    minus = math.sqrt(max(0.0, s2 - 2.0 * a_de_m * a_di_m * c))
    den = math.sqrt(s2 + plus * minus)
    return 0.0 if den == 0.0 else math.sqrt(2.0) * a_de_m * a_di_m * abs(c) / den


def deadband_rad(a_de_m: float, a_di_m: float, min_sep_m: float) -> float:
    """Largest e/i angle (rad, in [0, pi/2]) whose separation is still ``min_sep_m`` (0 if none)."""
    if rw_min_separation_m(a_de_m, a_di_m, 0.0) <= min_sep_m:
        return 0.0
    # rw_min_separation_m(a_de_m, a_di_m, mid) written out, its angle-free factors computed
    # once (the same operations in the same order: the same bisection, bit for bit)
    s2 = a_de_m * a_de_m + a_di_m * a_di_m
    k2 = 2.0 * a_de_m * a_di_m
    q = math.sqrt(2.0) * a_de_m * a_di_m
    cos, sqrt = math.cos, math.sqrt
    lo, hi = 0.0, 0.5 * math.pi
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        c = cos(mid)
        x = s2 + k2 * c
        y = s2 - k2 * c
        den = sqrt(s2 + sqrt(x if x > 0.0 else 0.0) * sqrt(y if y > 0.0 else 0.0))
        if (0.0 if den == 0.0 else q * abs(c) / den) >= min_sep_m:
            lo = mid
        else:
            hi = mid
    return lo


def i_vector(rel: Relative) -> tuple[float, float]:
    """Relative i-vector (rad): (Delta i, sin i Delta Omega)."""
    return rel.di_rad, math.sin(rel.i_rad) * rel.draan_rad


def ei_angle_rad(rel: Relative) -> float:
    """e/i angle ``theta_e - theta_i`` (rad, wrapped to [-pi, pi))."""
    ix, iy = i_vector(rel)
    return wrap_pi(math.atan2(rel.dey, rel.dex) - math.atan2(iy, ix))


def relative_positions_m(rel: Relative, u_rad: np.ndarray) -> np.ndarray:
    """Mean relative position (R, T, N) in m of the chaser at the target's arguments of
    latitude ``u_rad`` (linear map of the relative mean elements; shape (3, len(u)))."""
    a = rel.a_m
    ix, iy = i_vector(rel)
    c, s = np.cos(u_rad), np.sin(u_rad)
    r = rel.da_m - a * (rel.dex * c + rel.dey * s)
    t = rel.along_track_m + 2.0 * a * (rel.dex * s - rel.dey * c)
    n = a * (ix * s - iy * c)
    return np.vstack((r, t, n))


_GUARD_U = np.linspace(0.0, 2.0 * math.pi, GUARD_U_STEPS, endpoint=False)
_GUARD_COS, _GUARD_SIN = np.cos(_GUARD_U), np.sin(_GUARD_U)


def guard_nodes(nav: OnboardState, t_ns: int, horizon_s: float) -> tuple[list[int], list[tuple]]:
    """The guard's prediction nodes over ``horizon_s`` (every ``GUARD_NODE_S``) and the relative
    elements at each (``nav.relative_geometry_at``: the numbers of ``nav.relative_at``)."""
    times = [t_ns + int(k * GUARD_NODE_S * NS_PER_S) for k in range(int(horizon_s // GUARD_NODE_S) + 1)]
    return times, nav.relative_geometry_at(times)


def min_range_lower_bound_m(cols: list[tuple]) -> float:
    """A lower bound (m) of the predicted range at every node of ``cols`` (:func:`guard_nodes`)
    and every u: at a node the position is ``(da, along, 0)`` plus the e/i ellipse, whose
    radial and along-track parts ``-a|de| cos(u - theta_e)``, ``2 a|de| sin(u - theta_e)`` are
    never both small, so ``|range| >= a|de| - |(da, along)|`` (triangle inequality)."""
    return min(a * math.hypot(dex, dey) - math.hypot(da, along) for a, da, dex, dey, along, _, _ in cols)


def horizon_lower_bound_m(nav: OnboardState, t_ns: int, horizon_s: float) -> float:
    """A lower bound (m) of :func:`min_range_lower_bound_m` over every node within ``horizon_s``
    from the relative elements at ``t_ns`` alone (-inf when it cannot tell).

    Over ``tau <= horizon_s`` the relative e-vector, the difference of two vectors turning at
    the chaser's and the target's argp_dot, loses at most ``|d argp_dot| tau e_chaser`` of its
    size, and the along-track offset grows at most at ``a (|du_dot| + |cos i dOmega_dot|)``
    (while du and dOmega stay far from the +-pi wrap: else -inf); so
    ``a (|de| - |d argp_dot| H e_c) - |(da, |along| + a (...) H)|``."""
    rates = nav.relative_rates(t_ns)
    if rates is None:
        return -math.inf
    d_argp, du_dot, draan_dot, e_c = rates
    rel = nav.relative_at(t_ns)
    h = max(0.0, horizon_s)
    if abs(rel.du_rad) + abs(du_dot) * h >= 3.0 or abs(rel.draan_rad) + abs(draan_dot) * h >= 3.0:
        return -math.inf
    a = rel.a_m
    along = abs(rel.along_track_m) + a * (abs(du_dot) + abs(math.cos(rel.i_rad) * draan_dot)) * h
    return a * (rel.de - abs(d_argp) * h * e_c) - math.hypot(rel.da_m, along)


def predict_min_range(nav: OnboardState, t_ns: int, horizon_s: float) -> tuple[float, int]:
    """Smallest predicted range (m) over ``horizon_s`` from the onboard mean elements, and when
    (the first node of the smallest): :func:`min_range_at_nodes` of :func:`guard_nodes`."""
    return min_range_at_nodes(*guard_nodes(nav, t_ns, horizon_s))


def min_range_at_nodes(times: list[int], cols: list[tuple]) -> tuple[float, int]:
    """Smallest range (m) on the grid of u at the nodes ``times`` with relative elements ``cols``
    (:func:`guard_nodes`), and the first node of the smallest.

    :func:`relative_positions_m` at every node at once: the relative elements of the nodes as
    columns, the same element-wise operations in the same order, so the same numbers as one
    node at a time (tests/flight/test_keeping.py, tests/flight/test_fast_paths.py)."""
    cols = np.array(cols)
    a, da, dex, dey, along, ix, iy = (cols[:, j:j + 1] for j in range(7))
    c, s = _GUARD_COS, _GUARD_SIN
    # r = da - a (dex c + dey s), t = along + 2 a (dex s - dey c), n = a (ix s - iy c), in place
    # (the same operations on every element: + and * commute exactly)
    r = dex * c
    r += dey * s
    r *= a
    np.subtract(da, r, out=r)
    t = dex * s
    t -= dey * c
    t *= 2.0 * a
    t += along
    n = ix * s
    n -= iy * c
    n *= a
    r *= r
    t *= t
    n *= n
    r += t
    r += n
    # per node min over u of |(r, t, n)| (= np.linalg.norm(vstack((r, t, n)), axis=0)): the
    # square root is monotonic, so taken of the per-node minimum only
    d = np.sqrt(r.min(axis=1))
    k = int(np.argmin(d))
    return float(d[k]), times[k]


class KeepingGuidance(PhaseGuidance):
    """Circumnavigation: e/i deadband by i-vector resets, centre and Delta a trims, guard."""

    phase = Phase.CIRCUMNAVIGATION

    def __init__(self, ctx: GuidanceContext, kcfg: KeepingConfig, t_ns: int) -> None:
        super().__init__(ctx)
        self.k = kcfg
        self.step = KeepStep.COAST
        self.transfer: u_cor.AlongTrackTransfer | None = None
        self.n_resets = 0
        self.n_guard = 0

    # ------------------------------------------------------------------ geometry
    def _sense(self, rel: Relative) -> float:
        """+1 if the e-vector turns counter-clockwise against the i-vector (argp_dot > 0)."""
        return 1.0 if secular_rates(rel.a_m, 0.0, 0.0, rel.i_rad)[1] >= 0.0 else -1.0

    def deadband(self, rel: Relative) -> tuple[float, float]:
        """(phi_max, phi_aim) in rad after a reset: the current e-vector, the desired |di|."""
        d = self.ctx.desired
        phi_max = deadband_rad(rel.a_m * rel.de, rel.a_m * abs(d.delta_i_rad), self.k.min_rw_separation_m)
        return phi_max, max(MIN_DEADBAND_RAD, phi_max - self.k.deadband_margin_rad)

    def _e_need(self, rel: Relative) -> tuple[float, float]:
        """e-vector change that would make it parallel to the i-vector at the desired size
        (where along-track firings are placed: they help turn it back for free)."""
        ix, iy = i_vector(rel)
        th = math.atan2(iy, ix)
        de = self.ctx.desired.delta_e
        return de * math.cos(th) - rel.dex, de * math.sin(th) - rel.dey

    def _sizing(self, rel: Relative) -> Sizing:
        n = mean_motion(rel.a_m)
        acc = self.ctx.accel_m_s2()
        mn = self.ctx.cfg.min_burn_s
        return Sizing(acc, n, self.ctx.max_firing_s, mn, max(mn, along_track_seconds_for_da(self.k.da_tol_m, acc, n)))

    def _event(self, t_ns: int, severity: str, event_id: str, text: str) -> None:
        self.events.append(EventMsg(t_ns, "flight", severity, event_id, text))

    # ------------------------------------------------------------------ interface
    def _guard(self, rel: Relative, t_ns: int, sz: Sizing) -> BurnIntent | None:
        """Collision-risk guard: predicted range below ``guard_min_range_km`` within the horizon
        stops the sequence (step AVOID) and returns the along-track firing that drifts away;
        None when there is no risk (clearing AVOID once the range is back above
        GUARD_CLEAR_FACTOR times the threshold) or when the drift is already set."""
        ctx, k = self.ctx, self.k
        # the guard: the grid's minimum only when a lower bound does not clear the threshold
        # (first from the elements now, then node by node); in AVOID it is always needed
        rng = t_at = None
        clear = k.guard_min_range_m + GUARD_BOUND_MARGIN_M
        if self.step is KeepStep.AVOID or horizon_lower_bound_m(ctx.nav, t_ns, k.guard_horizon_s) < clear:
            times, cols = guard_nodes(ctx.nav, t_ns, k.guard_horizon_s)
            if self.step is KeepStep.AVOID or min_range_lower_bound_m(cols) < clear:
                rng, t_at = min_range_at_nodes(times, cols)
        if rng is not None and self.step is not KeepStep.AVOID and rng < k.guard_min_range_m:
            self.n_guard += 1
            self._event(t_ns, "warning", "collision_risk",
                        f"predicted range {rng:.0f} m in {(t_at - t_ns) / 3.6e12:.1f} h below "
                        f"{k.guard_min_range_m:.0f} m: keeping sequence ({self.step.value}) stopped, avoidance")
            self.step = KeepStep.AVOID
            self.transfer = None
        if self.step is KeepStep.AVOID:
            if rng < GUARD_CLEAR_FACTOR * k.guard_min_range_m:
                away = 1.0 if rel.along_track_m >= 0.0 else -1.0
                goal = ctx.da_star(rel) + away * k.avoid_drift_m_s / ctx.slope(rel)
                return along_track_step("keeping", goal, rel.da_m, self._e_need(rel), sz.accel_m_s2, sz.n_rad_s,
                                        sz.max_s, sz.min_s, note="collision avoidance: drift away along-track")
            self._event(t_ns, "info", "collision_risk_cleared",
                        f"predicted range >= {rng:.0f} m over {k.guard_horizon_days:.1f} d: keeping resumes")
            self.step = KeepStep.COAST
        return None

    def urgent_intent(self, rel: Relative, t_ns: int) -> BurnIntent | None:
        """The collision-risk guard alone: its avoidance firing, or None (it also clears the
        guard, as :meth:`intent` would). Tried with a suspect thruster too: an attempt costs
        nothing if the thruster is dead, and it is the probe if not."""
        return self._guard(rel, t_ns, self._sizing(rel))

    def intent(self, rel: Relative, t_ns: int) -> BurnIntent | None:
        ctx, k = self.ctx, self.k
        sz = self._sizing(rel)
        avoid = self._guard(rel, t_ns, sz)
        if avoid is not None or self.step is KeepStep.AVOID:
            return avoid
        phi = ei_angle_rad(rel)
        ix, iy = i_vector(rel)
        phi_now = deadband_rad(rel.a_m * rel.de, rel.a_m * math.hypot(ix, iy), k.min_rw_separation_m)
        phi_trig_now = max(MIN_DEADBAND_RAD, phi_now - k.deadband_margin_rad)
        sense = self._sense(rel)
        if self.step is KeepStep.COAST and (sense * phi > phi_trig_now or abs(phi) > phi_now):
            phi_max, phi_trig = self.deadband(rel)
            self.n_resets += 1
            sep = rw_min_separation_m(rel.a_m * rel.de, rel.a_m * math.hypot(ix, iy), phi)
            turn_i = k.reset_vector is ResetVector.I
            self._event(t_ns, "info", "keeping_i_reset" if turn_i else "keeping_e_reset",
                        f"e/i angle {math.degrees(phi):+.1f} deg (deadband +-{math.degrees(phi_trig):.1f}, "
                        f"separation {sep / 1e3:.2f} km): turning the {'i' if turn_i else 'e'}-vector to "
                        f"{-math.degrees(sense * phi_trig):+.1f} deg")
            self.step = KeepStep.I_RESET if turn_i else KeepStep.E_RESET
            self.transfer = None
        elif self.step in (KeepStep.I_RESET, KeepStep.E_RESET):
            phi_max, phi_trig = self.deadband(rel)     # (the aim of a reset only: not in coast)
        if self.step is KeepStep.I_RESET:
            th = math.atan2(rel.dey, rel.dex) + sense * phi_trig
            di = abs(ctx.desired.delta_i_rad)
            ix, iy = i_vector(rel)
            it = i_cor.toward(rel, (di * math.cos(th) - ix, di * math.sin(th) - iy), sz.accel_m_s2, sz.n_rad_s,
                              sz.max_s, sz.min_s, tol_rad=ctx.cfg.i_tol_rad, block="keeping")
            if it is not None:
                return it
            self.step = KeepStep.COAST
        if self.step is KeepStep.E_RESET:
            it = self._e_reset(rel, t_ns, sz, sense * phi_trig)
            if it is not None:
                return it
            self.step = KeepStep.COAST
        if self.transfer is not None and not self.transfer.done:
            return self._transfer_step(self.transfer, rel, t_ns, self._e_need(rel), sz)
        if abs(rel.along_track_m) > k.centre_tol_m:
            self.transfer = u_cor.AlongTrackTransfer("keeping", 0.0, ctx.cfg.centring_s, E_COR_MAX_OFFSET_M)
            return self._transfer_step(self.transfer, rel, t_ns, self._e_need(rel), sz)
        return along_track_step("keeping", ctx.da_star(rel), rel.da_m, self._e_need(rel), sz.accel_m_s2, sz.n_rad_s,
                                sz.max_s, sz.min_da_s, note="Delta a trim")

    def _e_reset(self, rel: Relative, t_ns: int, sz: Sizing, phi_aim: float) -> BurnIntent | None:
        """Along-track pair transfers turning the e-vector to ``-phi_aim`` from the i-vector
        (the setup's e_cor pair: first firing half the change, the reversed one the rest)."""
        ctx = self.ctx
        ix, iy = i_vector(rel)
        th = math.atan2(iy, ix) - phi_aim
        de = ctx.desired.delta_e
        need = (de * math.cos(th) - rel.dex, de * math.sin(th) - rel.dey)
        if self.transfer is not None and not self.transfer.done:
            return self._transfer_step(self.transfer, rel, t_ns, need, sz)
        err = math.hypot(*need)
        if err <= ctx.cfg.e_tol:
            return None
        half = along_track_seconds_for_de(0.5 * err, sz.accel_m_s2, sz.n_rad_s, rel.a_m, sz.max_s)
        self.transfer = u_cor.AlongTrackTransfer("keeping", 0.0, ctx.cfg.centring_s, E_COR_MAX_OFFSET_M,
                                                 min_first_da_m=2.0 * sz.accel_m_s2 * half / sz.n_rad_s)
        return self._transfer_step(self.transfer, rel, t_ns, need, sz)

    def on_interrupted(self, t_ns: int) -> None:
        """An e-vector reset pair past its first firing is dropped (its second half was timed
        for the orbit after the first): ``_e_reset`` sizes a new pair from fresh data."""
        tr = self.transfer
        if self.step is KeepStep.E_RESET and tr is not None and not tr.done and tr.state is not u_cor.TransferState.START:
            self._event(t_ns, "info", "e_cor_replanned",
                        f"keeping e-vector pair interrupted (transfer {tr.state.value}): planned again from fresh data")
            self.transfer = None

    def done(self, rel: Relative, t_ns: int) -> str | None:
        return None     # the last phase

    @property
    def idle(self) -> bool:
        return self.step is KeepStep.COAST and (self.transfer is None or self.transfer.done)
