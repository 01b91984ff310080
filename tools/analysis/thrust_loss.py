"""Passive safety under a permanent thrust loss (issue 10 item 3; ``epg safety``).

For each start time s after the approach (every orbit through the ellipse setup, every 6 h
after), the thruster is assumed never to fire again from s on: both spacecraft coast from the
logged truth with the run's own truth model (the manifest's scenario: same force model and
integrator settings) for the horizon H (7 days), and the minimum 3-D range and the minimum
radial–cross-track separation sqrt(R² + W²) over [s, s + H] are reported, with the worst start.

Cost: the coasting trajectory from s follows the logged truth until the next firing p(s) would
have started (no firing in between, so the log *is* the coasting truth there, evaluated densely
by :func:`tools.analysis.dense.dense_relative`); only from p(s) on does it need a propagation.
Starts sharing the same p share one propagated branch, so the number of propagations is the
number of firings after the approach (plus one beyond the end of the log, plus starts inside a
firing), not the number of starts. A start inside a firing branches at s itself (the logged state
there, the rest of the firing dropped). Every trajectory is sampled every 10 s.

Frames and units: target RSW frame (R radial, S along-track, W cross-track), metres; times UTC
ns, reported in days since the epoch.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from interfaces.astro.constants import MU_EARTH_M3_S2
from interfaces.timeutil import NS_PER_DAY
from tools.analysis import dense as dense_mod

SETUP_PHASES = ("ellipse_setup",)
EVERY_AFTER_NS = 6 * 3600 * 10**9


@dataclasses.dataclass
class StartResult:
    t_ns: int
    phase: str
    min_range_m: float
    min_range_t_ns: int
    min_rw_m: float
    min_rw_t_ns: int
    branch_ns: int | None      # where the coasting trajectory leaves the log (None: never, within the log)


def start_times(data) -> list[int]:
    """Truth sample times: every orbit from the end of the approach through the ellipse setup,
    every 6 h after it, up to the last sample."""
    t = np.intersect1d(data.truth["target"].t_ns, data.truth["chaser"].t_ns)
    t0 = data.phase_end("approach")
    if t0 is None or not len(t):
        return []
    setup_end = data.phase_end("ellipse_setup") or int(t[-1])
    tt = data.truth["target"]
    j = min(int(np.searchsorted(tt.t_ns, t0)), len(tt.t_ns) - 1)
    r, v = tt.r_m[j], tt.v_m_s[j]
    a = 1.0 / (2.0 / np.linalg.norm(r) - float(np.dot(v, v)) / MU_EARTH_M3_S2)
    period_ns = int(2 * math.pi * math.sqrt(a**3 / MU_EARTH_M3_S2) * 1e9)
    out: list[int] = []
    nxt = t0
    for tk in t[t >= t0].tolist():
        if tk >= nxt:
            out.append(tk)
            nxt = min(tk + period_ns, setup_end) if tk < setup_end else tk + EVERY_AFTER_NS
    return out


def _branch_point(burns, s: int) -> int | None:
    """Where the coasting trajectory from s leaves the logged truth: s if a firing is on at s,
    else the start of the next firing (None: no firing after s)."""
    for b in burns:
        if b.start_ns < s < b.stop_ns:
            return s
        if b.start_ns >= s:
            return b.start_ns
    return None


def _grid(e: int, a_ns: int, b_ns: int, step_ns: int) -> np.ndarray:
    """a, then every step from the epoch in (a, b]."""
    k0 = (a_ns - e) // step_ns + 1
    g = e + step_ns * np.arange(k0, (b_ns - e) // step_ns + 1, dtype=np.int64)
    return np.concatenate([[a_ns], g]).astype(np.int64)


def _union_grid(e: int, points: list[int], b_ns: int, step_ns: int) -> np.ndarray:
    """The sorted union of ``_grid(e, p, end_p, step_ns)`` over branch points ``points`` whose
    intervals [p, end_p] chain into one merged interval ending at ``b_ns``: the epoch-aligned steps in
    (min p, b] plus the (possibly unaligned) points themselves, built directly (no sort of the
    concatenated grids)."""
    pts = np.unique(np.asarray(points, dtype=np.int64))
    aligned = _grid(e, int(pts[0]), b_ns, step_ns)[1:]
    pos = np.searchsorted(aligned, pts)
    new = (pos >= len(aligned)) | (aligned[np.minimum(pos, len(aligned) - 1)] != pts)
    return np.insert(aligned, pos[new], pts[new])


class _Track:
    """A relative trajectory (target RSW, m) at times ``t_ns`` with its range and sqrt(R² + W²)
    computed once, so each start's window is a slice (:meth:`minima`)."""

    def __init__(self, t_ns: np.ndarray, r_m: np.ndarray) -> None:
        d = dense_mod.DenseRelative(t_ns, r_m)
        self.t_ns, self.range_m, self.rw_m = t_ns, d.range_m, d.rw_m

    def minima(self, t0_ns: int, t1_ns: int, best: list) -> None:
        """Fold the minima over [t0, t1] (``DenseRelative.window`` bounds) into
        ``best = [range, t, rw, t]`` (a strictly smaller value replaces: the first minimum wins)."""
        lo = int(np.searchsorted(self.t_ns, t0_ns, side="left"))
        hi = int(np.searchsorted(self.t_ns, t1_ns, side="right"))
        if hi <= lo:
            return
        r, w = self.range_m[lo:hi], self.rw_m[lo:hi]
        i, j = int(np.argmin(r)), int(np.argmin(w))
        if r[i] < best[0]:
            best[0], best[1] = float(r[i]), int(self.t_ns[lo + i])
        if w[j] < best[2]:
            best[2], best[3] = float(w[j]), int(self.t_ns[lo + j])


def _coast_one(prop, tr, e: int, grid: np.ndarray) -> np.ndarray:
    """One spacecraft coasting from its truth sample at or before grid[0]; states (n, 7) at grid."""
    j = int(np.searchsorted(tr.t_ns, grid[0], side="right")) - 1
    t_j = (int(tr.t_ns[j]) - e) / 1e9
    g_s = (grid - e) / 1e9
    y = tr.state(j)
    if t_j < g_s[0]:
        y, _ = prop.propagate(t_j, y, g_s[0])
    return prop.propagate(g_s[0], y, g_s[-1], g_s)[1]


_WORK: dict = {}


def _task(job):
    """Worker body (forked processes inherit the propagators and the log data)."""
    name, grid = job
    data, props = _WORK["data"], _WORK["props"]
    return _coast_one(props[name], data.truth[name], data.epoch_ns, grid)


def _prewarm(props, data, jobs_list: list) -> None:
    """Before forking: extend the shared Earth-orientation and Sun/Moon node tables to the last
    grid time and load the compiled integrator once here, so the workers inherit both instead of
    each building them (the tables are exact functions of time, so the results do not change)."""
    t_max_s = max((int(g[-1]) - data.epoch_ns) / 1e9 for _, g in jobs_list)
    for prop in props.values():
        prop.env.ensure(t_max_s)
    tr = data.truth["target"]
    t0_s = (int(tr.t_ns[0]) - data.epoch_ns) / 1e9
    props["target"].propagate(t0_s, tr.state(0), t0_s + 1.0)


def _run_tasks(jobs_list: list, props, data, jobs: int) -> list:
    _WORK.update(data=data, props=props)
    try:
        if jobs > 1 and len(jobs_list) > 1:
            import multiprocessing as mp

            try:
                ctx = mp.get_context("fork")
            except ValueError:  # no fork on this platform: one process
                return [_task(j) for j in jobs_list]
            _prewarm(props, data, jobs_list)
            with ctx.Pool(min(jobs, len(jobs_list))) as pool:
                return pool.map(_task, jobs_list, chunksize=1)
        return [_task(j) for j in jobs_list]
    finally:
        _WORK.clear()


def _coast_branches(props, data, need: dict, step_ns: int, jobs: int = 1) -> tuple[dict, float]:
    """Relative trajectory of every branch {p: (p, end)}: the chaser coasting from p, the target
    (which never fires: one coasting trajectory serves every branch) propagated once over the union
    of the branches; ``jobs`` processes. Returns ({p: _Track}, spacecraft-days propagated)."""
    e = data.epoch_ns
    grids = {p: _grid(e, p, end, step_ns) for p, end in need.items()}
    merged: list[list[int]] = []
    for p, end in sorted(need.items()):
        if merged and p <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], end)
        else:
            merged.append([p, end])
    t_grids = [_union_grid(e, [p for p in grids if a <= p <= b], b, step_ns) for a, b in merged]
    order = sorted(grids)
    # longest first, so two processes finish together
    tasks = [("target", g) for g in t_grids] + [("chaser", grids[p]) for p in order]
    idx = sorted(range(len(tasks)), key=lambda i: -len(tasks[i][1]))
    res = dict(zip(idx, _run_tasks([tasks[i] for i in idx], props, data, jobs)))
    target = [(g, res[i]) for i, g in enumerate(t_grids)]
    days = sum((b - a) / NS_PER_DAY for a, b in merged)
    out = {}
    for k, p in enumerate(order):
        grid = grids[p]
        tg, ty = next((g, y) for g, y in target if g[0] <= p <= g[-1])
        yt = ty[np.searchsorted(tg, grid)]
        yc = res[len(t_grids) + k]
        days += (grid[-1] - grid[0]) / NS_PER_DAY
        out[p] = _Track(grid, dense_mod.rsw_position(yt[:, :3], yt[:, 3:6], yc[:, :3]))
    return out, days


def analyse(data, horizon_days: float = 7.0, logged=None, props=None, step_s: float = dense_mod.STEP_S,
            jobs: int = 2) -> dict:
    """Thrust-loss table of a run (:class:`tools.analysis.logdata.LogData`); module docstring.

    ``logged``: the dense relative trajectory after the approach when the caller has it; ``jobs``:
    processes for the propagations (forked, so they share the propagators built here).
    Returns {"horizon_days", "starts": [StartResult], "worst_...", "branches", "propagated_days"}.
    """
    horizon_ns = round(horizon_days * NS_PER_DAY)
    step_ns = round(step_s * 1e9)
    starts = start_times(data)
    out = {"horizon_days": horizon_days, "starts": [], "branches": 0, "propagated_days": 0.0}
    if not starts:
        return out
    t_log_end = int(min(data.truth["target"].t_ns[-1], data.truth["chaser"].t_ns[-1]))
    if logged is None:
        logged = dense_mod.dense_relative(data, starts[0], t_log_end, step_s)
    # branch point per start; a branch beyond the log end starts at the last sample
    plan = {}
    for s in starts:
        p = _branch_point(data.burns, s)
        if p is not None and p >= s + horizon_ns:
            p = None
        if p is None and s + horizon_ns > t_log_end:
            p = t_log_end
        plan[s] = p
    need: dict[int, int] = {}
    for s, p in plan.items():
        if p is not None:
            need[p] = max(need.get(p, p), s + horizon_ns)
    if need and props is None:
        props, _ = dense_mod.propagators(data)
    branches, out["propagated_days"] = _coast_branches(props, data, need, step_ns, jobs) if need else ({}, 0.0)
    out["branches"] = len(branches)
    phases = data.phase_at(starts)
    log_track = _Track(logged.t_ns, logged.r_m)
    for s, ph in zip(starts, phases):
        p = plan[s]
        end = s + horizon_ns
        best = [math.inf, 0, math.inf, 0]
        log_track.minima(s, min(end, p if p is not None else t_log_end), best)
        if p is not None:
            branches[p].minima(p, end, best)
        r, tr, w, tw = best
        out["starts"].append(StartResult(s, str(ph), r, tr, w, tw, p))
    worst_r = min(out["starts"], key=lambda x: x.min_range_m)
    worst_w = min(out["starts"], key=lambda x: x.min_rw_m)
    day = lambda t: (t - data.epoch_ns) / NS_PER_DAY  # noqa: E731
    out.update({
        "worst_min_range_km": worst_r.min_range_m / 1e3, "worst_min_range_start_t_days": day(worst_r.t_ns),
        "worst_min_range_t_days": day(worst_r.min_range_t_ns),
        "worst_min_rw_km": worst_w.min_rw_m / 1e3, "worst_min_rw_start_t_days": day(worst_w.t_ns),
        "worst_min_rw_t_days": day(worst_w.min_rw_t_ns),
        "n_starts": len(out["starts"]),
        "first_start_t_days": day(starts[0]), "last_start_t_days": day(starts[-1]),
    })
    return out


def summary_entry(result: dict) -> dict:
    """The worst case for summary.json (``thrust_loss``)."""
    keys = ("horizon_days", "n_starts", "first_start_t_days", "last_start_t_days", "worst_min_range_km",
            "worst_min_range_start_t_days", "worst_min_range_t_days", "worst_min_rw_km", "worst_min_rw_start_t_days",
            "worst_min_rw_t_days", "branches", "propagated_days")
    out = {k: result[k] for k in keys if k in result}
    out["method"] = ("coast from the logged truth at each start (every orbit through the ellipse setup, every 6 h "
                     "after), truth model of the run, relative state every 10 s")
    return out


def rows(data, result: dict) -> list[tuple]:
    """(start day, phase, min range km, at day, min sqrt(R²+W²) km, at day, branch day or '')."""
    d = lambda t: (t - data.epoch_ns) / NS_PER_DAY  # noqa: E731
    return [(d(r.t_ns), r.phase, r.min_range_m / 1e3, d(r.min_range_t_ns), r.min_rw_m / 1e3, d(r.min_rw_t_ns),
             "" if r.branch_ns is None else d(r.branch_ns)) for r in result["starts"]]


def plot(data, result: dict, path) -> None:
    """PNG: minimum range and minimum sqrt(R² + W²) over the horizon against the start time."""
    from tools.analysis.report import _mpl

    plt = _mpl()
    fig, axes = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    rs = rows(data, result)
    x = np.array([r[0] for r in rs])
    for ax, col, label, key in ((axes[0], 2, "min 3-D range (km)", "range"),
                                (axes[1], 4, "min √(R² + W²) (km)", "rw")):
        y = np.array([r[col] for r in rs])
        ax.plot(x, y, marker=".", ms=3, lw=0.8, color="k")
        k = int(np.argmin(y))
        ax.plot([x[k]], [y[k]], marker="v", color="tab:red", ls="none",
                label=f"worst {y[k] * 1e3:.0f} m from a loss at day {x[k]:.2f}")
        ax.axhline(1.0, color="tab:orange", ls="--", lw=1.0, label="1 km")
        if np.all(y > 0):
            ax.set_yscale("log")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
        ax.legend(loc="lower right", fontsize=8)
    axes[-1].set_xlabel("time of the thrust loss (days since epoch)")
    fig.suptitle(f"Permanent thrust loss: the next {result['horizon_days']:g} days coasting (truth model)")
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=0.9 / w, right=1 - 0.25 / w, bottom=0.6 / h, top=1 - 0.6 / h, hspace=0.1)
    fig.savefig(path, dpi=110)
    plt.close(fig)
