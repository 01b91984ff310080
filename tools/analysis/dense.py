"""The relative trajectory between the logged truth samples, densely (every 10 s by default).

The truth log holds both spacecraft's GCRF states every 600 s; a minimum of the radial–cross-track
separation can fall between two samples (issue 10: 0.136 km sampled, ~10 m true). Two ways:

* :func:`dense_relative` (the summary's, no propagator): a degree-7 Hermite interpolation of the
  relative position in the target's RSW frame through four consecutive samples (position and
  velocity at each; the interval is the middle one, one-sided at the ends). The RSW velocity is the
  exact time derivative of the RSW coordinates: ``ρ' = M (d' - ω × d)`` with the frame rate
  ``ω = (h/r²) Ŵ + (r a_W / h) R̂`` (the second term, the frame's roll about the radial axis from
  the out-of-plane acceleration, is evaluated with point mass + J2; it is ~1.3e-6 rad/s and worth
  0.7-3 m of interpolation error if left out, tests/tools/test_dense.py). The relative motion has frequencies 0 and ~n in this
  frame, so the error is ~ (nh)^8 A / 8! x 0.32 ≈ 4 mm for h = 600 s, A = 14 km. A firing makes
  the acceleration jump by F/m (1.5e-3 m/s²); for a stencil that touches a firing, its
  Clohessy–Wiltshire response P(t) (constant thrust along the chaser's RSW axis rotated into the
  target's frame, linear in time through the mass flow, exact discretisation with ``expm``) is
  subtracted from the samples, the smooth remainder interpolated, and P added back. Measured
  against :func:`propagated_relative` on the default run (the six ellipse-setup firings and the
  circumnavigation): see ``DENSE_ERROR_M`` and ``tests/tools/test_dense.py``.
* :func:`propagated_relative`: both spacecraft re-propagated from each logged sample to the next
  with the truth propagator of the run's scenario (same force model, the logged firings applied
  from the thruster's started/stopped events), sampled every ``step_s`` from its dense output.
  The reference; too slow for the post-run summary (~2 s to build the propagators).

Frames and units: GCRF and target RSW (R radial, S along-track, W cross-track), metres, UTC ns.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from interfaces.astro.constants import J2_EGM96, MU_EARTH_M3_S2, R_EARTH_EGM96_M
from interfaces.astro.frames import rsw_matrix

STEP_S = 10.0
#: Largest difference (m) between dense_relative and propagated_relative measured on the default
#: 101-day run (seed 1) from the end of the approach to the end (45.6 days, the six setup firings
#: included): max 0.13 m, 99th percentile 0.075 m, median 0.009 m; the minima of sqrt(R² + W²) and
#: of the range agree to 0.1 mm and 1.5 mm, the first-3-day peak-to-peak to 0.01 m.
DENSE_ERROR_M = 0.13
AXES = {"R": 0, "S": 1, "W": 2}


@dataclasses.dataclass
class DenseRelative:
    """Relative position (target RSW, m) at dense times (UTC ns)."""

    t_ns: np.ndarray
    r_m: np.ndarray  # (n, 3)

    @property
    def rw_m(self) -> np.ndarray:
        return np.hypot(self.r_m[:, 0], self.r_m[:, 2])

    @property
    def range_m(self) -> np.ndarray:
        return np.linalg.norm(self.r_m, axis=1)

    def window(self, t0_ns: int | None, t1_ns: int | None) -> "DenseRelative":
        lo = 0 if t0_ns is None else int(np.searchsorted(self.t_ns, t0_ns, side="left"))
        hi = len(self.t_ns) if t1_ns is None else int(np.searchsorted(self.t_ns, t1_ns, side="right"))
        return DenseRelative(self.t_ns[lo:hi], self.r_m[lo:hi])


# ------------------------------------------------------------------ frame kinematics
def _j2_accel(r: np.ndarray) -> np.ndarray:
    """Point mass + J2 (about GCRF z) acceleration (m/s²), (n, 3)."""
    rn = np.linalg.norm(r, axis=1, keepdims=True)
    z2 = (r[:, 2:3] / rn) ** 2
    k = 1.5 * J2_EGM96 * MU_EARTH_M3_S2 * R_EARTH_EGM96_M**2 / rn**5
    a = -MU_EARTH_M3_S2 * r / rn**3
    a[:, :2] -= k * r[:, :2] * (1 - 5 * z2)
    a[:, 2:] -= k * r[:, 2:] * (3 - 5 * z2)
    return a


def point_mass_accel(r: np.ndarray) -> np.ndarray:
    """Two-body acceleration (m/s²), (n, 3): no out-of-plane part, so the RSW frame does not roll."""
    return -MU_EARTH_M3_S2 * r / np.linalg.norm(r, axis=1, keepdims=True) ** 3


def rsw_state(r_t, v_t, r_c, v_c, accel=_j2_accel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ρ, ρ', M): chaser minus target in the target RSW frame and its exact time derivative
    (frame rate with the radial roll term, module docstring); inputs (n, 3) GCRF.

    ``accel(r)``: the target's acceleration model for the roll term (point mass + J2 for the
    truth; :func:`point_mass_accel` for a two-body case)."""
    m = rsw_matrix(r_t, v_t)
    d, dd = r_c - r_t, v_c - v_t
    h = np.cross(r_t, v_t)
    hn = np.linalg.norm(h, axis=1)
    rn = np.linalg.norm(r_t, axis=1)
    a_w = np.einsum("ni,ni->n", accel(r_t), m[:, 2])
    omega = (hn / rn**2)[:, None] * m[:, 2] + (rn * a_w / hn)[:, None] * m[:, 0]
    rho = np.einsum("nij,nj->ni", m, d)
    rho_dot = np.einsum("nij,nj->ni", m, dd - np.cross(omega, d))
    return rho, rho_dot, m


def rsw_position(r_t, v_t, r_c) -> np.ndarray:
    """ρ alone: chaser minus target in the target RSW frame (the first output of
    :func:`rsw_state`, same operations, so the same bits), (n, 3) from (n, 3) GCRF inputs."""
    return np.einsum("nij,nj->ni", rsw_matrix(r_t, v_t), r_c - r_t)


# ------------------------------------------------------------------ Hermite
def _hermite_coeffs(u: np.ndarray, f: np.ndarray, df: np.ndarray) -> np.ndarray:
    """Newton coefficients of the Hermite interpolant with doubled nodes.

    u: (m, 4) node abscissae; f, df: (m, 4, 3) values and derivatives (per unit of u).
    Returns (m, 8, 3).
    """
    z = np.repeat(u, 2, axis=1)                          # (m, 8)
    q = np.repeat(f, 2, axis=1).astype(float)            # (m, 8, 3): zeroth differences
    coef = [q[:, 0]]
    for j in range(1, 8):
        num = q[:, 1:] - q[:, :-1]
        den = (z[:, j:] - z[:, :-j])[:, :, None]
        new = np.empty_like(num)
        with np.errstate(divide="ignore", invalid="ignore"):
            new[:] = num / np.where(den == 0, 1.0, den)
        if j == 1:  # repeated nodes: the divided difference is the derivative
            new[:, 0::2] = df
        q = new
        coef.append(q[:, 0])
    return np.stack(coef, axis=1), z


def _hermite_eval(coef: np.ndarray, z: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Evaluate (m, 8, 3) Newton coefficients at u (m,) -> (m, 3)."""
    p = coef[:, 7].copy()
    for j in range(6, -1, -1):
        p = p * (u - z[:, j])[:, None] + coef[:, j]
    return p


# ------------------------------------------------------------------ firings (CW response)
_T_S = 1000.0
_SCALE = np.repeat([1.0, _T_S, _T_S**2, _T_S**3], 3)


def _expm(a: np.ndarray, dt_s: float) -> np.ndarray:
    """exp(A dt) of the 12x12 augmented CW system by scaling and squaring of a Taylor series,
    in states scaled by powers of 1000 s so every entry is O(1) (scipy's expm costs ~20 ms per
    call here for this small matrix; this ~50 us; agreement ~1e-14 relative)."""
    m = (_SCALE[:, None] * a / _SCALE[None, :]) * dt_s
    norm = float(np.abs(m).sum(axis=0).max())
    sq = max(0, math.ceil(math.log2(norm / 0.25))) if norm > 0.25 else 0
    x = m / 2.0**sq
    e = np.eye(12)
    term = np.eye(12)
    for k in range(1, 16):
        term = term @ x / k
        e = e + term
    for _ in range(sq):
        e = e @ e
    return e / _SCALE[:, None] * _SCALE[None, :]


class _ThrustResponse:
    """Clohessy–Wiltshire response P(t) of the relative position to one firing (zero before it).

    Forcing: thrust F along ±axis of the chaser's RSW frame (rotated into the target's frame at
    the firing's start), magnitude F/m(t) with m linear in time between the logged start and stop
    masses. Exact discretisation of the linear system x' = A x + B u, u' = u1 (u1 constant while
    firing, u = 0 after) with the matrix exponential of the augmented 12x12 system.
    """

    def __init__(self, burn, n_rad_s: float, m_t: np.ndarray, m_c: np.ndarray) -> None:
        self.t_on, self.t_off = burn.start_ns, burn.stop_ns
        e = np.zeros(3)
        e[AXES[burn.axis]] = burn.sign
        direction = m_t @ m_c.T @ e
        dur = (self.t_off - self.t_on) / 1e9
        a0 = burn.thrust_n / burn.mass_start_kg
        a1 = burn.thrust_n / burn.mass_stop_kg
        self.u0 = a0 * direction
        self.u1 = (a1 - a0) / dur * direction if dur > 0 else np.zeros(3)
        n = n_rad_s
        A = np.zeros((12, 12))
        A[0:3, 3:6] = np.eye(3)
        A[3, 0], A[3, 4] = 3 * n * n, 2 * n
        A[4, 3] = -2 * n
        A[5, 2] = -n * n
        A[3:6, 6:9] = np.eye(3)
        A[6:9, 9:12] = np.eye(3)
        self.A = A
        self._cache: dict[int, np.ndarray] = {}

    def _phi(self, dt_ns: int) -> np.ndarray:
        p = self._cache.get(dt_ns)
        if p is None:
            p = self._cache[dt_ns] = _expm(self.A, dt_ns / 1e9)
        return p

    def __call__(self, t_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(P, P') at times t_ns (any order), (n, 3) each."""
        t_ns = np.asarray(t_ns, dtype=np.int64)
        order = np.argsort(t_ns, kind="stable")
        out = np.zeros((len(t_ns), 6))
        x = np.concatenate([np.zeros(6), self.u0, self.u1])
        t = self.t_on
        for k in order:
            tk = int(t_ns[k])
            if tk <= self.t_on:
                continue
            if t < self.t_off < tk:
                x = self._phi(self.t_off - t) @ x
                x[6:] = 0.0
                t = self.t_off
            if tk > t:
                x = self._phi(tk - t) @ x
                t = tk
            if t >= self.t_off:
                x[6:] = 0.0
            out[k] = x[:6]
        return out[:, :3], out[:, 3:]


# ------------------------------------------------------------------ dense relative
def dense_relative(data, t0_ns: int | None = None, t1_ns: int | None = None,
                   step_s: float = STEP_S, accel=_j2_accel) -> DenseRelative:
    """Relative position every ``step_s`` over [t0, t1] (default: the whole log) from the logged
    truth, by thrust-compensated degree-7 Hermite interpolation (module docstring).

    ``data`` is a :class:`tools.analysis.logdata.LogData`. Grid: the truth sample times and
    ``step_s`` steps between them (so every sample is a grid point).
    """
    tt, tc = data.truth["target"], data.truth["chaser"]
    t_all, it, ic = np.intersect1d(tt.t_ns, tc.t_ns, return_indices=True)
    if len(t_all) == 0:
        return DenseRelative(np.zeros(0, dtype=np.int64), np.zeros((0, 3)))
    lo = 0 if t0_ns is None else max(0, int(np.searchsorted(t_all, t0_ns, side="right")) - 3)
    hi = len(t_all) if t1_ns is None else min(len(t_all), int(np.searchsorted(t_all, t1_ns, side="left")) + 3)
    it, ic, t = it[lo:hi], ic[lo:hi], t_all[lo:hi]
    rho, rho_dot, m_t = rsw_state(tt.r_m[it], tt.v_m_s[it], tc.r_m[ic], tc.v_m_s[ic], accel)
    n_nodes = len(t)
    if n_nodes < 4:  # too few samples to interpolate: the samples themselves
        out = DenseRelative(t, rho)
        return out.window(t0_ns, t1_ns)
    step_ns = int(round(step_s * 1e9))
    n_int = n_nodes - 1
    k = np.arange(n_int)
    i0 = np.clip(k - 1, 0, n_nodes - 4)
    idx = i0[:, None] + np.arange(4)[None, :]             # (n_int, 4) stencil nodes
    scale = float(np.median(np.diff(t))) / 1e9             # s per unit of u
    base = t[i0]
    u_nodes = (t[idx] - base[:, None]) / 1e9 / scale
    f = rho[idx]
    df = rho_dot[idx] * scale
    span = np.stack([t[idx[:, 0]], t[idx[:, 3]]], axis=1)
    # firings touching a stencil: subtract their CW response there
    corr: dict[int, list] = {}
    if data.burns:
        rt = tt.r_m[it]
        n_mean = np.sqrt(MU_EARTH_M3_S2 / np.linalg.norm(rt, axis=1) ** 3)
        for b in data.burns:
            hit = np.flatnonzero((span[:, 0] < b.stop_ns) & (span[:, 1] > b.start_ns))
            if not hit.size:
                continue
            j = int(np.clip(np.searchsorted(t, b.start_ns) - 1, 0, n_nodes - 1))
            m_c = rsw_matrix(tc.r_m[ic[j]], tc.v_m_s[ic[j]])
            resp = _ThrustResponse(b, float(n_mean[j]), m_t[j], m_c)
            for kk in hit:
                corr.setdefault(int(kk), []).append(resp)
        for kk, resps in corr.items():
            for resp in resps:
                p, pd = resp(t[idx[kk]])
                f[kk] = f[kk] - p
                df[kk] = df[kk] - pd * scale
    coef, z = _hermite_coeffs(u_nodes, f, df)
    h_ns = np.diff(t)
    n_pts = -(-h_ns // step_ns)                            # points per interval (t_k included, t_k+1 not)
    offsets = np.concatenate([[0], np.cumsum(n_pts)])
    total = int(offsets[-1]) + 1
    out_t = np.empty(total, dtype=np.int64)
    out_r = np.empty((total, 3))
    for j in range(int(n_pts.max())):
        sel = np.flatnonzero(n_pts > j)
        tj = t[sel] + j * step_ns
        u = (tj - base[sel]) / 1e9 / scale
        out_t[offsets[sel] + j] = tj
        out_r[offsets[sel] + j] = _hermite_eval(coef[sel], z[sel], u)
    out_t[-1], out_r[-1] = t[-1], rho[-1]
    for kk, resps in corr.items():
        a, b = offsets[kk], offsets[kk + 1]
        for resp in resps:
            out_r[a:b] += resp(out_t[a:b])[0]
    return DenseRelative(out_t, out_r).window(t0_ns, t1_ns)


# ------------------------------------------------------------------ truth propagator
def propagators(data):
    """The run's truth propagators {"target", "chaser"} and the thruster's Isp, from the manifest's scenario."""
    from tools.runtime.composition import build_sim

    sc = data.scenario()
    if sc is None:
        raise ValueError("the log's manifest has no scenario_text: cannot rebuild the truth model")
    sim = build_sim(sc)
    return sim.prop, sim.isp_s


def propagate_chaser(prop, isp_s: float, t0_s: float, y0: np.ndarray, t1_s: float, sample_s: np.ndarray,
                     burns, epoch_ns: int) -> tuple[np.ndarray, np.ndarray]:
    """Chaser from t0 to t1 (s since the epoch) with the firings ``burns`` (logdata.Burn) applied
    (split at every switch, as the simulator does); returns (y1, samples (n, 7))."""
    from sim.dynamics.propagator import ThrustSpec

    cuts = {t0_s, t1_s}
    for b in burns:
        for sw in ((b.start_ns - epoch_ns) / 1e9, (b.stop_ns - epoch_ns) / 1e9):
            if t0_s < sw < t1_s:
                cuts.add(sw)
    cuts = sorted(cuts)
    samples = np.zeros((len(sample_s), 7))
    y = np.asarray(y0, float)
    for a, b_ in zip(cuts[:-1], cuts[1:]):
        mid_ns = epoch_ns + round((a + b_) / 2 * 1e9)
        spec = None
        for b in burns:
            if b.start_ns <= mid_ns < b.stop_ns:
                spec = ThrustSpec(axis=AXES[b.axis], sign=b.sign, thrust_n=b.thrust_n, isp_s=isp_s)
        sel = np.flatnonzero((sample_s >= a) & (sample_s <= b_))
        y, ys = prop.propagate(a, y, b_, sample_s[sel] if sel.size else None, spec)
        samples[sel] = ys
    return np.asarray(y, float), samples


def propagated_relative(data, t0_ns: int, t1_ns: int, step_s: float = STEP_S, props=None) -> DenseRelative:
    """Reference: both spacecraft re-propagated with the truth model from each logged sample to
    the next (firings applied), relative position every ``step_s`` (module docstring)."""
    props, isp = props or propagators(data)
    tt, tc = data.truth["target"], data.truth["chaser"]
    t_all, it, ic = np.intersect1d(tt.t_ns, tc.t_ns, return_indices=True)
    a = max(0, int(np.searchsorted(t_all, t0_ns, side="right")) - 1)
    b = min(len(t_all) - 1, int(np.searchsorted(t_all, t1_ns, side="left")))
    step_ns = int(round(step_s * 1e9))
    ts, rs = [], []
    e = data.epoch_ns
    for k in range(a, b):
        ta, tb = int(t_all[k]), int(t_all[k + 1])
        grid = np.arange(ta, tb, step_ns, dtype=np.int64)
        g_s = (grid - e) / 1e9
        _, yt = props["target"].propagate((ta - e) / 1e9, tt.state(it[k]), (tb - e) / 1e9, g_s)
        _, yc = propagate_chaser(props["chaser"], isp, (ta - e) / 1e9, tc.state(ic[k]), (tb - e) / 1e9, g_s,
                                 data.burns, e)
        rho, _, _ = rsw_state(yt[:, :3], yt[:, 3:6], yc[:, :3], yc[:, 3:6])
        ts.append(grid)
        rs.append(rho)
    rho, _, _ = rsw_state(tt.r_m[it[b]][None], tt.v_m_s[it[b]][None], tc.r_m[ic[b]][None], tc.v_m_s[ic[b]][None])
    ts.append(np.array([t_all[b]], dtype=np.int64))
    rs.append(rho)
    return DenseRelative(np.concatenate(ts), np.concatenate(rs)).window(t0_ns, t1_ns)

