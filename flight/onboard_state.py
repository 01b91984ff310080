"""What the chaser knows: uplinked mean elements propagated on board, and its own GNSS.

- From each accepted uplink: target and chaser mean elements (Eckstein-Hechler, from the
  ground) at their epochs, with 1-sigma. Propagated with J2 secular rates
  (:mod:`flight.orbit`); firings executed after the chaser's epoch are added with the
  finite-burn Gauss equations, so the estimate stays current between uplinks.
- Uncertainty: sigma of (a, ex, ey, i, raan, u) at epoch, with the along-track part
  growing as ``sigma_u(t)^2 = sigma_u0^2 + (3/2 n sigma_a / a * dt)^2``.
- From its own GNSS fixes: the current argument of latitude and its rate, to put burns at
  given orbit locations (nodes, apsides of the relative e-vector, quarter orbits). A fix
  inconsistent with the onboard orbit by far more than the mean/osculating difference is
  rejected (``fix_gate``): it never times a firing.
- Data older than ``stale_limit_s`` (several missed uplinks) is *stale*: no firing.
- The ground fits each contact's whole arc of fixes: a chaser estimate whose arc contains a
  firing is not used (the onboard estimate, propagated through the firing, is kept).
Every quantity has an explicit "not yet" state (``None``) until its first input arrives.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flight.orbit import TWO_PI, MeanState, apply_burn, mean_motion, propagate, propagate_with, secular_rates
from flight.targets import Relative, relative
from interfaces.astro.constants import MU_EARTH_M3_S2
from interfaces.astro.elements import argument_of_latitude, argument_of_latitude_one, wrap_pi_one


@dataclass(frozen=True, slots=True)
class ExecutedBurn:
    start_ns: int
    stop_ns: int
    axis: str
    accel_m_s2: float   # signed


@dataclass(frozen=True, slots=True)
class Innovation:
    """A clean uplinked chaser estimate against the onboard prediction (thruster health).

    ``d_rel``: measured minus predicted relative elements ``(da, dex, dey, di, dOmega, du)``
    (SI, rad) at the estimate's epoch ``epoch_ns``; ``sigma_rel`` their 1-sigma (chaser and
    target uplinked sigmas combined); ``a_m``, ``i_rad`` the target's, for scaling to metres.
    """

    epoch_ns: int
    d_rel: tuple
    sigma_rel: tuple
    a_m: float
    i_rad: float


class Fix:
    """The newest GNSS fix: time, and the argument of latitude ``u_rad`` (rad) and radius ``r_m``
    (m) of its GCRF state, computed on first use (a fix arrives every minute; they are read only
    when a firing is placed, so most fixes never need them; same functions, same values)."""

    __slots__ = ("t_ns", "_r", "_v", "_u_rad", "_r_m")

    def __init__(self, t_ns: int, r_gcrf_m, v_gcrf_m_s, u_rad: float | None = None,
                 r_m: float | None = None) -> None:
        self.t_ns = t_ns
        self._r, self._v = tuple(r_gcrf_m), tuple(v_gcrf_m_s)
        self._u_rad: float | None = u_rad     # given when the fix gate computed them already
        self._r_m: float | None = r_m

    @property
    def u_rad(self) -> float:
        if self._u_rad is None:
            self._u_rad = float(argument_of_latitude(np.asarray(self._r, dtype=float),
                                                     np.asarray(self._v, dtype=float)))
        return self._u_rad

    @property
    def r_m(self) -> float:
        if self._r_m is None:
            self._r_m = float(np.linalg.norm(np.asarray(self._r, dtype=float)))
        return self._r_m


SIGMA_ORDER = ("a_m", "ex", "ey", "i_rad", "raan_rad", "u_rad")

#: Fix gate (``OnboardState.fix_gate``): the osculating semi-major axis of a fix (vis-viva)
#: and its radius beyond ``a (1 +- e)`` may differ from the onboard mean orbit by J2's short
#: periodic terms, ~10 km in a at 550 km (3/2 J2 (R/a)^2 a) and less in r: 30 km is 3x that.
FIX_GATE_A_M = 30e3
#: ...and its argument of latitude from the last accepted fix advanced at the mean rate by
#: the short-periodic u (~1e-3 rad, 7 km) plus rate errors: 30 km along the orbit.
FIX_GATE_ALONG_M = 30e3
#: The along-track check only against an accepted fix at most this many orbits old (after
#: a longer gap only the absolute checks, so fixes are taken again after an outage).
FIX_GATE_REF_ORBITS = 2.0
#: After this many fixes in a row rejected by the along-track check alone, the next one that
#: passes the absolute checks is accepted (the reference itself may have been the bad one).
FIX_GATE_RESEED = 3
#: Without uplinked elements: a plausible LEO radius (m) and |v - circular speed| (m/s).
FIX_GATE_R_RANGE_M = (6.5e6, 8.0e6)
FIX_GATE_DV_CIRC_M_S = 500.0
#: Fast path of the gate's absolute checks (``OnboardState.set_fix``): a fix inside the
#: limits by more than this (m), by a radius and vis-viva from plain sums (numpy's ``norm``
#: and dot may round the last bit differently: ~1e-9 m in r, ~1e-7 m in a), passes the exact
#: checks too, so only fixes near a limit are checked again the exact way.
FIX_GATE_FAST_MARGIN_M = 1.0
_FAST_LIM_M = FIX_GATE_A_M - FIX_GATE_FAST_MARGIN_M
_REF_ANGLE_RAD = FIX_GATE_REF_ORBITS * TWO_PI
#: No element-dependent time limit on a cached post-firing state (:meth:`OnboardState._chaser_post`).
_ALWAYS_NS = -(1 << 63)


def mean_state_from_payload(d: dict, scenario_epoch_ns: int = 0) -> tuple[MeanState, tuple]:
    """MeanState and sigma from one uplinked element set.

    Keys ``a_m, ex, ey, i_rad, raan_rad, u_rad`` and the epoch as ``epoch_t_s`` (s since the
    scenario epoch, ``interfaces.uplink_frame``) or ``epoch_ns`` (UTC ns); ``sigma`` a dict
    with the same element keys or a sequence in that order.
    """
    if "epoch_ns" in d:
        epoch_ns = int(d["epoch_ns"])
    else:
        epoch_ns = scenario_epoch_ns + int(round(float(d["epoch_t_s"]) * 1e9))
    s = MeanState(epoch_ns, float(d["a_m"]), float(d["ex"]), float(d["ey"]), float(d["i_rad"]),
                  float(d["raan_rad"]) % TWO_PI, float(d["u_rad"]) % TWO_PI)
    for k, x in zip(("a_m", "ex", "ey", "i_rad", "raan_rad", "u_rad"), (s.a_m, s.ex, s.ey, s.i_rad, s.raan_rad, s.u_rad)):
        if not math.isfinite(x):
            raise ValueError(f"{k} is not finite")
    if not (6.4e6 < s.a_m < 8e6):
        raise ValueError(f"a_m {s.a_m} out of range")
    sig = d.get("sigma", (0.0,) * 6)
    if isinstance(sig, dict):
        sig = [sig.get(k, 0.0) for k in SIGMA_ORDER]
    sigma = tuple(float(x) for x in sig)
    return s, sigma


def _diff(c: MeanState, t: MeanState) -> tuple:
    """Chaser minus target elements (a, ex, ey, i, raan, u), angles wrapped."""
    return (c.a_m - t.a_m, c.ex - t.ex, c.ey - t.ey, c.i_rad - t.i_rad,
            wrap_pi_one(c.raan_rad - t.raan_rad), wrap_pi_one(c.u_rad - t.u_rad))


def _add(t: MeanState, d: tuple) -> MeanState:
    return MeanState(t.t_ns, t.a_m + d[0], t.ex + d[1], t.ey + d[2], t.i_rad + d[3],
                     (t.raan_rad + d[4]) % TWO_PI, (t.u_rad + d[5]) % TWO_PI)


class OnboardState:
    """Onboard navigation knowledge (mean elements + own orbit position)."""

    def __init__(self, stale_limit_s: float, scenario_epoch_ns: int = 0, gnss_rate_s: float = 60.0) -> None:
        self.stale_limit_s = stale_limit_s
        self.gnss_rate_s = gnss_rate_s
        self.n_chaser_skipped = 0
        self.last_update_skipped = False
        self.clean_since_burn = 0
        self.k_min = 0.25
        self.scenario_epoch_ns = scenario_epoch_ns
        self.target: MeanState | None = None
        self.chaser: MeanState | None = None
        self.sigma_target: tuple = (0.0,) * 6
        self.sigma_chaser: tuple = (0.0,) * 6
        self.burns: list[ExecutedBurn] = []
        self.fix: Fix | None = None
        self.n_uplinks = 0
        #: the last uplink's innovation when its chaser estimate was used (None otherwise)
        self.innovation: Innovation | None = None
        self.n_fixes_rejected = 0
        self._along_rejects = 0
        # Caches of pure functions of the (immutable) states, keyed by identity: secular rates
        # of the target and the chaser, and the chaser after its booked firings.
        self._target_key: MeanState | None = None
        self._target_rates: tuple = ()
        self._chaser_key: MeanState | None = None
        self._chaser_u_rate = 0.0
        self._post_key: tuple = (None, None)
        self._post: tuple = ()

    # ------------------------------------------------------------------ inputs
    def set_uplink(self, payload: dict) -> None:
        """Accept an uplinked pair of element sets (raises ValueError on a bad payload).

        The chaser is kept *relative to the target*: mean elements of both spacecraft share
        large common-mode variations the mean theory leaves (tesseral, luni-solar: the
        target's mean i moves by hundredths of a degree in a day) which cancel only in the
        difference at one epoch. So the onboard relative state is updated:

        - the target is replaced by the new estimate;
        - the relative elements are blended, ``rel = pred + K (meas - pred)`` with
          ``K = max(1 / (m + 1), k_min)`` and ``m`` the clean updates since the last firing
          (a running mean between firings, full trust right after one);
        - if a firing happened inside the arc the ground fitted (its fit mixes the orbits
          before and after), the measurement is not used: ``rel = pred``.
        """
        t, st = mean_state_from_payload(payload["target"], self.scenario_epoch_ns)
        c, sc = mean_state_from_payload(payload["chaser"], self.scenario_epoch_ns)
        n_fixes = payload["chaser"].get("n_fixes")
        arc_s = (n_fixes * self.gnss_rate_s if n_fixes else self.stale_limit_s) + 2 * self.gnss_rate_s
        arc0 = c.t_ns - int(arc_s * 1e9)
        tc = propagate(t, c.t_ns)
        self.n_uplinks += 1
        self.innovation = None
        if self.chaser is None or self.target is None:
            self.target, self.sigma_target = t, st
            self.chaser, self.sigma_chaser = c, sc
            self.clean_since_burn = 1
            return
        pred = _diff(self.chaser_at(c.t_ns), self.target_at(c.t_ns))
        contaminated = any(b.start_ns < c.t_ns and b.stop_ns > arc0 for b in self.burns)
        burned = any(b.stop_ns > self.chaser.t_ns and b.start_ns < c.t_ns for b in self.burns)
        if contaminated:
            rel = pred
            self.n_chaser_skipped += 1
            self.last_update_skipped = True
            self.clean_since_burn = 0
        else:
            meas = _diff(c, tc)
            self.innovation = Innovation(c.t_ns, tuple(wrap_pi_one(q - p) if j in (4, 5) else q - p
                                                       for j, (p, q) in enumerate(zip(pred, meas))),
                                         tuple(math.hypot(x, y) for x, y in zip(sc, st)), tc.a_m, tc.i_rad)
            m = 0 if burned else self.clean_since_burn
            k = max(1.0 / (m + 1), self.k_min)
            rel = tuple(p + k * (wrap_pi_one(q - p) if j in (4, 5) else q - p) for j, (p, q) in enumerate(zip(pred, meas)))
            self.clean_since_burn = m + 1
            self.last_update_skipped = False
            self.sigma_chaser = sc
        self.target, self.sigma_target = t, st
        self.chaser = _add(tc, rel)
        self.burns = [b for b in self.burns if b.stop_ns > c.t_ns - int(self.stale_limit_s * 1e9)]

    def add_burn(self, start_ns: int, stop_ns: int, axis: str, accel_m_s2: float) -> None:
        self.burns.append(ExecutedBurn(start_ns, stop_ns, axis, accel_m_s2))
        self.burns.sort(key=lambda b: b.start_ns)

    def set_fix(self, t_ns: int, r_gcrf_m, v_gcrf_m_s) -> str | None:
        """Take a GNSS fix (GCRF, m, m/s) unless ``fix_gate`` rejects it; returns the
        rejection reason (None: taken, or an old fix ignored).

        Fast path (one fix a minute): with uplinked elements, a fix clearly inside the gate's
        absolute limits goes straight to the along-track check: the same tests with
        ``FIX_GATE_FAST_MARGIN_M`` to spare, on a radius and ``v^2`` from plain sums (within a
        few ulps of numpy's) and the mean e of the state after the firings (the same as at
        ``t_ns`` up to the rounding of one rotation). Any other fix goes through
        :meth:`fix_gate` with numpy's radius, as before. Same decisions, texts, stored fix."""
        f = self.fix
        if f is not None and t_ns <= f.t_ns:
            return None
        rx, ry, rz = r = tuple(map(float, r_gcrf_m))
        vx, vy, vz = v = tuple(map(float, v_gcrf_m_s))
        u = argument_of_latitude_one(rx, ry, rz, vx, vy, vz)
        c = self.chaser
        if c is not None:
            key = self._post_key
            post = self._post if key[0] is c and key[1] == self.burns else self._chaser_post()
            if t_ns >= post[2]:
                rn = math.sqrt(rx * rx + ry * ry + rz * rz)
                v2 = vx * vx + vy * vy + vz * vz
                if 1e6 < rn < 1e8 and v2 < 1e9:        # (false for NaN too)
                    inv_a = 2.0 / rn - v2 / MU_EARTH_M3_S2
                    if inv_a > 0.0 and abs(1.0 / inv_a - post[3]) < _FAST_LIM_M and post[4] < rn < post[5]:
                        # the along-track check (_along_check, written out for the common case)
                        if f is not None:
                            if c is not self._chaser_key:
                                self.u_rate_rad_s()
                            rate = self._chaser_u_rate
                            dt_s = (t_ns - f.t_ns) * 1e-9
                            if dt_s * rate <= _REF_ANGLE_RAD and c.a_m * abs(
                                    (u - f.u_rad - rate * dt_s + math.pi) % TWO_PI - math.pi) > FIX_GATE_ALONG_M:
                                why = self._along_check(t_ns, u)   # (counts the rejects, says why)
                                if why is not None:
                                    self.n_fixes_rejected += 1
                                    return why
                        self._along_rejects = 0
                        self.fix = Fix(t_ns, r, v, u_rad=u)  # (r_m computed by the Fix if ever needed)
                        return None
        r_arr = np.asarray(r_gcrf_m, dtype=float)
        why = self.fix_gate(t_ns, r_arr, np.asarray(v_gcrf_m_s, dtype=float), u)
        if why is not None:
            self.n_fixes_rejected += 1
            return why
        self.fix = Fix(t_ns, r, v, u_rad=u, r_m=float(np.linalg.norm(r_arr)))
        return None

    def fix_gate(self, t_ns: int, r: np.ndarray, v: np.ndarray, u_rad: float) -> str | None:
        """Why a fix is not consistent with the onboard orbit (None: it is).

        Absolute: the fix's osculating a (vis-viva ``1/a = 2/r - v^2/mu``) within
        ``FIX_GATE_A_M`` of the mean a, and its radius within ``a (1 +- e)`` widened by the
        same; without elements, a LEO radius and a near-circular speed. Relative: its
        argument of latitude within ``FIX_GATE_ALONG_M / a`` of the last accepted fix's
        advanced at the mean rate (that fix at most ``FIX_GATE_REF_ORBITS`` old; only with
        elements: a rate from one fix's radius is off by ~e).
        """
        rn = float(np.linalg.norm(r))
        v2 = float(v @ v)
        if not (math.isfinite(rn) and math.isfinite(v2)) or rn <= 0.0:
            return "not finite"
        if self.chaser is None:
            lo, hi = FIX_GATE_R_RANGE_M
            if not lo <= rn <= hi:
                return f"radius {rn / 1e3:.1f} km is not a LEO radius"
            dv = abs(math.sqrt(v2) - math.sqrt(MU_EARTH_M3_S2 / rn))
            if dv > FIX_GATE_DV_CIRC_M_S:
                return f"speed {math.sqrt(v2):.1f} m/s is {dv:.0f} m/s off the circular speed"
        else:
            c = self.chaser_at(t_ns)          # firings since the uplink included
            a = c.a_m
            e = math.hypot(c.ex, c.ey)
            inv_a = 2.0 / rn - v2 / MU_EARTH_M3_S2
            if inv_a <= 0.0 or abs(1.0 / inv_a - a) > FIX_GATE_A_M:
                return (f"osculating a {1.0 / inv_a / 1e3 if inv_a > 0 else math.inf:.1f} km vs mean "
                        f"{a / 1e3:.1f} km")
            if not a * (1 - e) - FIX_GATE_A_M <= rn <= a * (1 + e) + FIX_GATE_A_M:
                return f"radius {rn / 1e3:.1f} km outside the mean orbit's {a * (1 - e) / 1e3:.1f}-{a * (1 + e) / 1e3:.1f} km"
        return self._along_check(t_ns, u_rad)

    def _along_check(self, t_ns: int, u_rad: float) -> str | None:
        """:meth:`fix_gate`'s relative check (the absolute ones passed)."""
        f = self.fix
        if f is not None and self.chaser is not None:   # (a rate from one radius is too rough)
            rate = self.u_rate_rad_s()
            dt_s = (t_ns - f.t_ns) * 1e-9
            if dt_s * rate <= FIX_GATE_REF_ORBITS * TWO_PI:
                along = self.chaser.a_m * abs(wrap_pi_one(u_rad - f.u_rad - rate * dt_s))
                if along > FIX_GATE_ALONG_M:
                    self._along_rejects += 1
                    if self._along_rejects <= FIX_GATE_RESEED:
                        return f"{along / 1e3:.1f} km along the orbit from the prediction"
        self._along_rejects = 0
        return None

    # ------------------------------------------------------------------ queries
    @property
    def have_elements(self) -> bool:
        return self.target is not None and self.chaser is not None

    def data_age_s(self, t_ns: int) -> float:
        if not self.have_elements:
            return math.inf
        return (t_ns - self.target.t_ns) * 1e-9

    def chaser_age_s(self, t_ns: int) -> float:
        return math.inf if self.chaser is None else (t_ns - self.chaser.t_ns) * 1e-9

    def stale(self, t_ns: int) -> bool:
        return self.data_age_s(t_ns) > self.stale_limit_s

    def target_at(self, t_ns: int) -> MeanState:
        t = self.target
        if t is not self._target_key:
            self._target_key, self._target_rates = t, secular_rates(t.a_m, t.ex, t.ey, t.i_rad)
        return propagate_with(t, t_ns, self._target_rates)

    def _chaser_post(self) -> tuple:
        """The chaser estimate after all its booked firings: ``(state, its secular rates,
        valid_ns, ...)`` with ``chaser_at(t) == propagate(state, t)`` for ``t >= valid_ns``
        (every firing started before and ended by ``t``: the loop of :meth:`chaser_at` then
        flies each whole, whatever ``t``). Kept until the estimate or the firings change."""
        key = self._post_key
        if key[0] is not self.chaser or key[1] != self.burns:
            s = self.chaser
            valid = _ALWAYS_NS
            for b in self.burns:
                valid = max(valid, b.stop_ns, b.start_ns + 1)
                if b.stop_ns <= s.t_ns:
                    continue
                start = max(b.start_ns, s.t_ns)
                s = apply_burn(propagate(s, start), start, b.stop_ns, b.accel_m_s2, b.axis)
            a, e = s.a_m, math.hypot(s.ex, s.ey)
            # (+ the fix gate's fast bounds on the radius: a (1 -+ e) -+ the limit, less the margin)
            self._post = (s, secular_rates(s.a_m, s.ex, s.ey, s.i_rad), valid, a, a * (1 - e) - _FAST_LIM_M,
                          a * (1 + e) + _FAST_LIM_M)
            self._post_key = (self.chaser, list(self.burns))
        return self._post

    def chaser_at(self, t_ns: int) -> MeanState:
        post, rates, valid_ns = self._chaser_post()[:3]
        if t_ns >= valid_ns:
            return propagate_with(post, t_ns, rates)
        s = self.chaser
        for b in self.burns:
            if b.stop_ns <= s.t_ns or b.start_ns >= t_ns:
                continue  # before the estimate's epoch (already in it) or not yet flown
            start = max(b.start_ns, s.t_ns)
            stop = min(b.stop_ns, t_ns)
            s = apply_burn(propagate(s, start), start, stop, b.accel_m_s2, b.axis)
        return propagate(s, t_ns)

    def relative_at(self, t_ns: int) -> Relative:
        return relative(self.target_at(t_ns), self.chaser_at(t_ns))

    def relative_rates(self, t_ns: int) -> tuple | None:
        """Chaser minus target secular rates of the propagated states from ``t_ns`` on (rad/s):
        ``(argp_dot, u_dot, raan_dot)`` differences and the chaser's mean e; None while a
        booked firing is not whole at ``t_ns`` (the chaser's rates then change)."""
        post, (c_raan_dot, c_argp_dot, c_u_dot), valid_ns = self._chaser_post()[:3]
        if t_ns < valid_ns:
            return None
        self.target_at(t_ns)                    # (the target's rates, cached)
        t_raan_dot, t_argp_dot, t_u_dot = self._target_rates
        return c_argp_dot - t_argp_dot, c_u_dot - t_u_dot, c_raan_dot - t_raan_dot, math.hypot(post.ex, post.ey)

    def relative_geometry_at(self, times_ns) -> list[tuple]:
        """``(a_m, da_m, dex, dey, along_track_m, ix, iy)`` of ``relative_at(t)`` at each time
        (``ix, iy``: its i-vector ``(di, sin i dOmega)``, ``flight.guidance.keeping.i_vector``):
        the same numbers as those, computed in the same order (``propagate`` and
        ``flight.targets.relative`` written out), without building states or the drift
        terms (the guard's prediction asks for ~50 times per planning step)."""
        t = self.target
        post, (c_raan_dot, c_argp_dot, c_u_dot), valid_ns = self._chaser_post()[:3]
        self.target_at(t.t_ns)                  # (the target's rates, cached)
        t_raan_dot, t_argp_dot, t_u_dot = self._target_rates
        a, i = t.a_m, t.i_rad
        da, di = post.a_m - a, post.i_rad - i
        cos_i, sin_i = math.cos(i), math.sin(i)
        cos, sin, pi = math.cos, math.sin, math.pi
        out = []
        for tk in times_ns:
            if tk < valid_ns:                   # a firing not yet whole at tk: the plain way
                rel = self.relative_at(tk)
                out.append((rel.a_m, rel.da_m, rel.dex, rel.dey, rel.along_track_m, rel.di_rad,
                            sin(rel.i_rad) * rel.draan_rad))
                continue
            dt = (tk - t.t_ns) * 1e-9
            c, sn = cos(t_argp_dot * dt), sin(t_argp_dot * dt)
            tex, tey = c * t.ex - sn * t.ey, sn * t.ex + c * t.ey
            traan = (t.raan_rad + t_raan_dot * dt) % TWO_PI
            tu = (t.u_rad + t_u_dot * dt) % TWO_PI
            dt = (tk - post.t_ns) * 1e-9
            c, sn = cos(c_argp_dot * dt), sin(c_argp_dot * dt)
            cex, cey = c * post.ex - sn * post.ey, sn * post.ex + c * post.ey
            craan = (post.raan_rad + c_raan_dot * dt) % TWO_PI
            cu = (post.u_rad + c_u_dot * dt) % TWO_PI
            du = (cu - tu + pi) % TWO_PI - pi
            draan = (craan - traan + pi) % TWO_PI - pi
            out.append((a, da, cex - tex, cey - tey, a * (du + cos_i * draan), di, sin_i * draan))
        return out

    def sigma_along_track_m(self, t_ns: int) -> float:
        """1-sigma of the relative mean along-track offset at ``t_ns`` (m)."""
        if not self.have_elements:
            return math.inf
        a = self.target.a_m
        n = mean_motion(a)
        out = 0.0
        for s, sig in ((self.target, self.sigma_target), (self.chaser, self.sigma_chaser)):
            dt = (t_ns - s.t_ns) * 1e-9
            out += (a * sig[5]) ** 2 + (1.5 * n * sig[0] * dt) ** 2
        return math.sqrt(out)

    def u_rate_rad_s(self) -> float:
        c = self.chaser
        if c is not None:
            if c is not self._chaser_key:
                self._chaser_key, self._chaser_u_rate = c, secular_rates(c.a_m, c.ex, c.ey, c.i_rad)[2]
            return self._chaser_u_rate
        if self.fix is not None:
            return math.sqrt(MU_EARTH_M3_S2 / self.fix.r_m ** 3)
        raise ValueError("no orbit knowledge yet")

    def period_s(self) -> float:
        return TWO_PI / self.u_rate_rad_s()

    def time_at_u(self, u_rad: float, not_before_ns: int) -> int | None:
        """First time >= ``not_before_ns`` the chaser passes argument of latitude ``u_rad``
        (from the newest GNSS fix and the mean rate), whole seconds; None without a fix."""
        if self.fix is None:
            return None
        rate = self.u_rate_rad_s()
        dt = ((u_rad - self.fix.u_rad) % TWO_PI) / rate
        t = self.fix.t_ns + int(round(dt * 1e9))
        period_ns = int(round(TWO_PI / rate * 1e9))
        if t < not_before_ns:
            t += ((not_before_ns - t) // period_ns + 1) * period_ns
        return -(-t // 1_000_000_000) * 1_000_000_000

    def u_at(self, t_ns: int) -> float | None:
        if self.fix is None:
            return None
        return (self.fix.u_rad + self.u_rate_rad_s() * (t_ns - self.fix.t_ns) * 1e-9) % TWO_PI
