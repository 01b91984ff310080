"""Mission report from an MCAP log: PNG plots and one self-contained HTML page.

:func:`write_report` (what ``epg run`` calls at the end, and ``epg report``) uses the log data
``epg run`` already read (:mod:`tools.analysis.logdata`, one pass) and the run's summary
(``summary.json``: every figure in the tables comes from it, none is recomputed here), then
draws, in km and days with the paper's phase colours (RAAN red, approach green, ellipse setup
blue, circumnavigation cyan; commissioning grey):

* the chaser's trajectory in the target's RSW frame (from the logged truth): 3D and the
  R-S, R-W and S-W planes, over the proximity phases (ellipse setup, circumnavigation)
  when the run reached them, and over the whole run;
* relative distance over time; the radial–cross-track separation after the approach from the
  dense truth (:mod:`tools.analysis.dense`); ΔOE (a, e, i, Ω, u) from ``epg/flight/telemetry`` against
  the scenario's ``flight.desired``; thrust commands (``epg/flight/thrust``); cumulative
  ΔV (the truth's firing records, ``tools.analysis.logdata.Burn``); battery state of charge;
* the summary beside the paper's figures (:mod:`tools.analysis.paper`).

A plot whose topic is missing (a short run, no phase change yet) says "no data" instead
of failing. matplotlib is an optional dependency (``pip install -e '.[report]'``): without
it the page holds the tables and says so.

:func:`write_foxglove` writes a copy of the log with Foxglove-friendly channels for the
relative trajectory (``foxglove.PoseInFrame`` and ``foxglove.PosesInFrame`` in frame
``target_rsw``, metres), schemas and encoding from the Foxglove SDK (optional extra
``[foxglove]``).
"""
from __future__ import annotations

import base64
import dataclasses
import html
import importlib.util
import json
import math
import pathlib
import sys

import numpy as np

from interfaces import topics
from interfaces.timeutil import NS_PER_DAY, ns_to_iso
from tools.analysis import paper
from tools.analysis.logdata import PhaseTimeline

#: The paper's phase colours (AAS 23-296 figures); commissioning is not in the paper's plots.
PHASE_COLOURS = {
    "commissioning": "#9a9a9a",
    "raan": "red",
    "approach": "green",
    "ellipse_setup": "blue",
    "circumnavigation": "cyan",
    "keeping": "darkcyan",
}
PHASE_LABELS = {"commissioning": "commissioning", "raan": "RAAN", "approach": "approach",
                "ellipse_setup": "ellipse setup", "circumnavigation": "circumnavigation", "keeping": "ellipse keeping"}
PROXIMITY = ("ellipse_setup", "circumnavigation", "keeping")


class ReportUnavailable(RuntimeError):
    """matplotlib is not installed: plots cannot be drawn."""


# ------------------------------------------------------------------------------ data
@dataclasses.dataclass
class Series(PhaseTimeline):
    """What the plots need, in SI and UTC ns (converted to km/days only when drawn); days and phases
    as in the log data (:class:`tools.analysis.logdata.PhaseTimeline`)."""

    epoch_ns: int
    end_ns: int | None
    rel_t: np.ndarray          # (n,) ns
    rel_r_m: np.ndarray        # (n, 3) R, S, W
    rel_range_m: np.ndarray    # (n,)
    phase_changes: list        # [(t_ns, from, to, reason)]
    tm: dict                   # telemetry field -> array (t_ns under "t_ns")
    thrust: list               # ThrustCommandMsg
    stopped_t: np.ndarray      # executed firings (logdata.Burn): stop time (ns)
    stopped_dv: np.ndarray     # and the delta-v the truth delivered (m/s)
    desired: dict              # flight.desired of the scenario (km, deg as in the YAML)
    scenario_name: str
    dense: object = None       # tools.analysis.dense.DenseRelative after the approach, if computed


def series(data, dense=None) -> Series:
    """The plotted series of a :class:`tools.analysis.logdata.LogData` (no second read of the log)."""
    from interfaces import scenario as scenario_mod

    desired = {}
    try:
        sc = data.scenario()
        desired = dict(sc.data.get("flight", {}).get("desired", {})) if sc is not None else {}
    except scenario_mod.ScenarioError:
        desired = {}
    rel = data.rel
    stopped = sorted(data.burns, key=lambda b: b.stop_ns)   # delivered: the truth's record (logdata)
    s = Series(data.epoch_ns, data.end_ns, rel.t_ns, rel.r_m, rel.range_m, list(data.phase_changes), data.tm,
               list(data.thrust), np.array([b.stop_ns for b in stopped], dtype=np.int64),
               np.array([b.dv_m_s for b in stopped], dtype=float), desired, data.scenario_name)
    s.dense = dense
    return s


def load(log_path: str) -> Series:
    """Read the plotted topics of a log (one pass, :func:`tools.analysis.logdata.load`)."""
    from tools.analysis import logdata

    return series(logdata.load(log_path))


# ------------------------------------------------------------------------------ summary
def _paper_rows(summary: dict) -> list[tuple[str, str, str]]:
    """This run (from the summary) beside the paper (:mod:`tools.analysis.paper`)."""
    def f(v, fmt):
        return "not reached" if v is None else fmt.format(v)

    el = summary.get("ellipse_km")
    ext = None
    if isinstance(el, dict) and all(k in el for k in ("radial", "along_track", "cross_track")):
        ext = [el["radial"], el["along_track"], el["cross_track"]]
    return [
        ("RPO duration (start of RAAN phase → end of ellipse setup)", f(summary.get("rpo_days"), "{:.1f} d"),
         f"{paper.RPO_DAYS:.0f} d"),
        ("total ΔV", f(summary.get("total_dv_mps"), "{:.2f} m/s"),
         f"{paper.DV_M_S} m/s (of {paper.DV_CAPACITY_M_S} m/s)"),
        ("safety ellipse R × S × W (peak to peak, first 3 days of circumnavigation, dense truth)",
         "not reached" if ext is None else " × ".join(f"{x:.1f}" for x in ext) + " km",
         paper.ellipse_text() + " km"),
    ]


def summary_for(log_path: str, data=None) -> dict:
    """The run's summary: ``summary.json`` beside the log when it is newer than the log (``epg run``
    writes it just before the report), else computed (:func:`tools.analysis.summary.summarize`)."""
    from tools.analysis.summary import compute_summary

    cached = pathlib.Path(log_path).with_name("summary.json")
    try:
        if cached.stat().st_mtime >= pathlib.Path(log_path).stat().st_mtime:
            return dict(json.loads(cached.read_text()))
    except (OSError, ValueError):
        pass
    return compute_summary(log_path, data=data)


# ------------------------------------------------------------------------------ plots
def _mpl():
    if importlib.util.find_spec("matplotlib") is None:
        raise ReportUnavailable("matplotlib is not installed: no plots (install it with pip install -e '.[report]')")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _no_data(ax, what: str) -> None:
    text = getattr(ax, "text2D", ax.text)  # 3D axes place 2D text with text2D
    text(0.5, 0.5, f"no data\n({what})", ha="center", va="center", transform=ax.transAxes,
         fontsize=11, color="#666666")
    ax.set_xticks([])
    ax.set_yticks([])
    if hasattr(ax, "set_zticks"):
        ax.set_zticks([])


def _phase_runs(phase: np.ndarray):
    """(start, stop, phase) of contiguous runs; each run includes the next sample so lines join."""
    if not len(phase):
        return
    cut = np.flatnonzero(phase[1:] != phase[:-1]) + 1
    bounds = np.concatenate([[0], cut, [len(phase)]])
    for a, b in zip(bounds[:-1], bounds[1:]):
        yield a, min(b + 1, len(phase)), phase[a]


def _phase_legend(ax, present, loc="best", **kw) -> None:
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=PHASE_COLOURS.get(p, "k"), lw=2.5, label=PHASE_LABELS.get(p, p))
               for p in PHASE_COLOURS if p in present]
    if handles:
        ax.legend(handles=handles, loc=loc, fontsize=8, **kw)


def _shade_phases(ax, s: Series) -> None:
    """Background bands of the phases on a time axis (days)."""
    if not s.phase_changes:
        return
    t = [s.epoch_ns] + [c[0] for c in s.phase_changes]
    names = [s.initial_phase()] + [c[2] for c in s.phase_changes]
    t_end = s.end_ns or max(t)
    t.append(t_end)
    for a, b, p in zip(t[:-1], t[1:], names):
        ax.axvspan(*s.days([a, b]), color=PHASE_COLOURS.get(p, "k"), alpha=0.08, lw=0)


def _trajectory_planes(plt, s: Series, mask, title: str, equal: bool = True):
    fig, axes = plt.subplots(1, 3, figsize=(15, 5))
    planes = [("R–S plane", 1, 0, "S, along-track (km)", "R, radial (km)"),
              ("R–W plane", 2, 0, "W, cross-track (km)", "R, radial (km)"),
              ("S–W plane", 1, 2, "S, along-track (km)", "W, cross-track (km)")]
    if not mask.any():
        for ax, (name, *_rest) in zip(axes, planes):
            ax.set_title(name)
            _no_data(ax, "no epg/sim/relative samples")
        fig.suptitle(title)
        return fig
    r = s.rel_r_m[mask] / 1e3
    ph = s.phase_at(s.rel_t[mask])
    for ax, (name, ix, iy, xl, yl) in zip(axes, planes):
        for a, b, p in _phase_runs(ph):
            ax.plot(r[a:b, ix], r[a:b, iy], color=PHASE_COLOURS.get(p, "k"), lw=0.5)
        ax.plot(0, 0, marker="*", color="k", ms=10, ls="none", label="target")
        ax.set_title(name)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
        if equal:  # true shape of the ellipse; far-range views use the space instead
            ax.set_aspect("equal", adjustable="datalim")
    _phase_legend(axes[0], set(ph))
    fig.suptitle(title)
    return fig


def _trajectory_3d(plt, s: Series, mask, title: str):
    fig = plt.figure(figsize=(8, 7))
    ax = fig.add_subplot(projection="3d")
    ax.set_title(title)
    if not mask.any():
        _no_data(ax, "no epg/sim/relative samples")
        return fig
    r = s.rel_r_m[mask] / 1e3
    ph = s.phase_at(s.rel_t[mask])
    for a, b, p in _phase_runs(ph):
        ax.plot(r[a:b, 1], r[a:b, 2], r[a:b, 0], color=PHASE_COLOURS.get(p, "k"), lw=0.5)
    ax.scatter([0], [0], [0], marker="*", color="k", s=80)
    ax.set_xlabel("S, along-track (km)")
    ax.set_ylabel("W, cross-track (km)")
    ax.set_zlabel("R, radial (km)")
    _phase_legend(ax, set(ph), loc="upper left")
    return fig


def _time_plot(plt, title: str, ylabel: str, height_in: float = 4.5, grid: str = "major"):
    """One 11 in wide figure with a single axis of time since epoch (days), titled and gridded."""
    fig, ax = plt.subplots(figsize=(11, height_in))
    ax.set_title(title)
    ax.set_xlabel("time since epoch (days)")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3, which=grid)
    return fig, ax


def _range(plt, s: Series):
    fig, ax = plt.subplots(figsize=(11, 4.5))
    ax.set_title("Relative distance chaser–target")
    if not len(s.rel_t):
        _no_data(ax, "no epg/sim/relative samples")
        return fig
    d = s.days(s.rel_t)
    ph = s.phase_at(s.rel_t)
    for a, b, p in _phase_runs(ph):
        ax.plot(d[a:b], s.rel_range_m[a:b] / 1e3, color=PHASE_COLOURS.get(p, "k"), lw=1.0)
    if np.all(s.rel_range_m > 0) and s.rel_range_m.max() / max(s.rel_range_m.min(), 1e-9) > 50:
        ax.set_yscale("log")
    ax.set_xlabel("time since epoch (days)")
    ax.set_ylabel("distance (km)")
    ax.grid(alpha=0.3, which="both")
    _phase_legend(ax, set(ph))
    return fig


def _delta_oe(plt, s: Series):
    rows = [("delta_a_m", "Δa (km)", 1e-3, "delta_a_km", 1.0),
            ("delta_e_vec", "|Δe vector|", 1.0, "delta_e", 1.0),
            ("delta_i_rad", "Δi (deg)", 180 / math.pi, "delta_i_deg", 1.0),
            ("delta_raan_rad", "ΔΩ (deg)", 180 / math.pi, "delta_raan_deg", 1.0),
            ("delta_u_rad", "Δu (deg)", 180 / math.pi, "delta_u_deg", 1.0)]
    fig, axes = plt.subplots(len(rows), 1, figsize=(11, 12), sharex=True)
    fig.suptitle("Mean-element differences chaser − target (onboard, epg/flight/telemetry) vs desired")
    t = s.tm.get("t_ns")
    have = t is not None and len(t) > 0
    if have and "have_uplink" in s.tm:
        keep = s.tm["have_uplink"].astype(bool)
        have = keep.any()
    for ax, (key, label, scale, dkey, dscale) in zip(axes, rows):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        if key == "delta_e_vec" and "delta_ex" in s.tm and "delta_ey" in s.tm:
            s.tm[key] = np.hypot(s.tm["delta_ex"], s.tm["delta_ey"])
        if not have or key not in s.tm:
            _no_data(ax, "no telemetry with uplinked elements yet")
            continue
        d = s.days(t[keep])
        y = s.tm[key][keep] * scale
        if key == "delta_e_vec" and "delta_e" in s.tm:
            ax.plot(d, s.tm["delta_e"][keep], color="k", lw=0.6, ls=":", label="|e chaser| − |e target|")
        ph = s.phase_at(t[keep])
        _shade_phases(ax, s)
        for a, b, p in _phase_runs(ph):
            ax.plot(d[a:b], y[a:b], color=PHASE_COLOURS.get(p, "k"), lw=1.0)
        if dkey in s.desired:
            ax.axhline(float(s.desired[dkey]) * dscale, color="k", ls="--", lw=1.0, label="desired")
            ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time since epoch (days)")
    if have:
        _phase_legend(axes[0], set(s.phase_at(t[keep])), loc="upper left")
    return fig


def _separation(plt, s: Series, summary: dict):
    """Radial–cross-track separation sqrt(R² + W²) after the approach: the dense truth (minimum per
    600 s interval, so no dip is lost at this scale) beside the 600 s samples."""
    fig, ax = _time_plot(plt, "Radial–cross-track separation √(R² + W²) after the approach (passive safety)",
                         "separation (km)", grid="both")
    d = s.dense
    if d is None or not len(d.t_ns):
        _no_data(ax, "approach not finished")
        return fig
    _shade_phases(ax, s)
    rw = d.rw_m
    per = max(1, int(round(600e9 / max(int(np.median(np.diff(d.t_ns))) if len(d.t_ns) > 1 else 600e9, 1))))
    n = len(rw) // per * per
    if n:
        mins = rw[:n].reshape(-1, per).min(axis=1)
        ax.plot(s.days(d.t_ns[:n:per]), mins / 1e3, color="k", lw=0.8, label="dense truth (10 s), min per 600 s",
                zorder=3)
    m = s.rel_t >= d.t_ns[0]
    ax.plot(s.days(s.rel_t[m]), np.hypot(s.rel_r_m[m, 0], s.rel_r_m[m, 2]) / 1e3, color="tab:orange", lw=0.4,
            label="600 s log samples", zorder=1)
    ax.set_xlim(*s.days([d.t_ns[0], d.t_ns[-1]]))
    t_min = summary.get("min_rw_separation_t_days")
    if t_min is not None:
        ax.plot([t_min], [summary["min_rw_separation_km"]], marker="v", color="tab:red", ls="none",
                label=f"minimum {summary['min_rw_separation_km'] * 1e3:.0f} m at day {t_min:.2f}")
    if np.all(rw > 0):
        ax.set_yscale("log")
    ax.legend(loc="lower left", fontsize=8)
    return fig


def _thrust(plt, s: Series):
    fig, axes = plt.subplots(3, 1, figsize=(11, 6.5), sharex=True)
    fig.suptitle("Thrust commands (epg/flight/thrust), chaser RSW axes")
    for ax, axis in zip(axes, "RSW"):
        ax.set_ylabel(f"{axis} thrust (mN)")
        ax.grid(alpha=0.3)
        cmds = [c for c in s.thrust if c.axis == axis]
        if not s.thrust:
            _no_data(ax, "no thrust commands")
            continue
        if not cmds:
            ax.text(0.5, 0.5, f"no commands along {axis}", ha="center", va="center", transform=ax.transAxes,
                    color="#666666")
            ax.set_ylim(-1, 1)
        for c in cmds:
            a, b = s.days([c.start_ns, c.stop_ns])
            ax.fill_between([a, max(b, a + 1e-4)], 0, c.sign * c.thrust_n * 1e3,
                            color=PHASE_COLOURS.get(s.phase_at([c.t_ns])[0], "k"), step="pre", lw=0.8)
        ax.axhline(0, color="k", lw=0.5)
    if s.thrust:
        present = set(s.phase_at([c.t_ns for c in s.thrust]))
        _phase_legend(axes[0], present, loc="upper left")
        lo, hi = s.days([s.epoch_ns, s.end_ns or max(c.stop_ns for c in s.thrust)])
        axes[-1].set_xlim(lo, hi)
    axes[-1].set_xlabel("time since epoch (days)")
    return fig


def _dv(plt, s: Series):
    fig, ax = _time_plot(plt, "Cumulative ΔV", "ΔV (m/s)")
    if not len(s.stopped_t) and not len(s.tm.get("dv_used_m_s", [])):
        _no_data(ax, "no burns")
        return fig
    _shade_phases(ax, s)
    if len(s.stopped_t):
        d = s.days(s.stopped_t)
        cum = np.cumsum(s.stopped_dv)
        end = s.days([s.end_ns])[0] if s.end_ns else d[-1]
        ax.step(np.concatenate([[0.0], d, [end]]), np.concatenate([[0.0], cum, [cum[-1]]]), where="post",
                color="k", lw=1.5, label="delivered (truth, epg/sim/firing)")
    if len(s.tm.get("dv_used_m_s", [])):
        ax.plot(s.days(s.tm["t_ns"]), s.tm["dv_used_m_s"], color="tab:orange", lw=1.0, ls="--",
                label="commanded, onboard (telemetry)")
    ax.axhline(paper.DV_M_S, color="tab:purple", ls=":", lw=1.2, label=f"paper total {paper.DV_M_S} m/s")
    ax.legend(loc="upper left", fontsize=8)
    return fig


def _soc(plt, s: Series):
    fig, ax = _time_plot(plt, "Battery state of charge (telemetry)", "SoC (%)", height_in=4.0)
    if not len(s.tm.get("soc", [])):
        _no_data(ax, "no telemetry")
        return fig
    _shade_phases(ax, s)
    soc = s.tm["soc"] * 100
    ax.plot(s.days(s.tm["t_ns"]), soc, color="k", lw=0.5)
    ax.set_ylim(max(0.0, float(soc.min()) - 5.0), 101)
    _phase_legend(ax, set(s.phase_at(s.tm["t_ns"])), loc="lower left")
    return fig


def _margins(fig) -> None:
    """Fixed margins in inches (matplotlib's constrained layout cost ~40 % of the report's time)."""
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=1.0 / w, right=1 - 0.25 / w, bottom=0.6 / h, top=1 - 0.65 / h,
                        hspace=0.35 if h < 10 else 0.2, wspace=0.3)


def plot_all(s: Series, out_dir: pathlib.Path, summary: dict | None = None,
             jobs: int = 2) -> list[tuple[str, pathlib.Path]]:
    """Draw every figure as a PNG in ``out_dir`` (``jobs`` processes); returns (caption, path) pairs."""
    summary = summary or {}
    plt = _mpl()
    all_mask = np.ones(len(s.rel_t), dtype=bool)
    prox = s.phase_at(s.rel_t) if len(s.rel_t) else np.array([], dtype=object)
    prox_mask = np.isin(prox, PROXIMITY) if len(prox) else all_mask
    near = bool(prox_mask.any())
    near_title = ("Relative trajectory in the target's RSW frame: ellipse setup and circumnavigation" if near
                  else "Relative trajectory in the target's RSW frame (proximity phases not reached)")
    figures = [
        ("trajectory_3d", "Relative trajectory, 3D (target RSW)",
         lambda: _trajectory_3d(plt, s, prox_mask if near else all_mask, near_title if near else
                                "Relative trajectory in the target's RSW frame (whole run)")),
        ("trajectory_planes", "Relative trajectory, R–S, R–W, S–W planes",
         lambda: _trajectory_planes(plt, s, prox_mask if near else all_mask, near_title if near else
                                    "Relative trajectory in the target's RSW frame (whole run)", equal=near)),
        ("trajectory_full", "Relative trajectory over the whole run",
         lambda: _trajectory_planes(plt, s, all_mask, "Relative trajectory in the target's RSW frame (whole run)",
                                    equal=False)),
        ("range", "Relative distance", lambda: _range(plt, s)),
        ("separation", "Radial–cross-track separation (dense truth)", lambda: _separation(plt, s, summary)),
        ("delta_oe", "ΔOE against the desired values", lambda: _delta_oe(plt, s)),
        ("thrust", "Thrust commands", lambda: _thrust(plt, s)),
        ("delta_v", "Cumulative ΔV", lambda: _dv(plt, s)),
        ("soc", "Battery state of charge", lambda: _soc(plt, s)),
    ]
    if not near:
        figures = [f for f in figures if f[0] != "trajectory_full"]
    paths = _draw_all(plt, [(make, out_dir / f"{stem}.png") for stem, _, make in figures], jobs)
    return [(caption, path) for (_, caption, _), path in zip(figures, paths)]


_FIGURES: list = []


def _draw(plt, k: int) -> pathlib.Path:
    make, path = _FIGURES[k]
    fig = make()
    _margins(fig)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _draw_forked(k: int) -> str:
    return str(_draw(_mpl(), k))


def _draw_all(plt, figures: list, jobs: int) -> list[pathlib.Path]:
    """Draw the figures, in ``jobs`` forked processes when there are several (matplotlib is
    single-threaded: ~0.2 s of CPU per figure, half the report's time)."""
    _FIGURES[:] = figures
    try:
        if jobs > 1 and len(figures) > 1:
            import multiprocessing as mp

            try:
                ctx = mp.get_context("fork")
            except ValueError:  # no fork on this platform
                ctx = None
            if ctx is not None:
                with ctx.Pool(min(jobs, len(figures))) as pool:
                    return [pathlib.Path(p) for p in pool.map(_draw_forked, range(len(figures)), chunksize=1)]
        return [_draw(plt, k) for k in range(len(figures))]
    finally:
        _FIGURES.clear()


# ------------------------------------------------------------------------------ HTML
def _table(rows, head) -> str:
    cells = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{cells}</tr>{body}</table>"


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return ", ".join(_fmt(x) for x in v)
    if isinstance(v, dict):
        return json.dumps(v)
    return str(v)


def write_report(log_path: str, out_dir, data=None, summary: dict | None = None, dense=None) -> pathlib.Path:
    """Write the PNGs and ``report.html`` (images embedded) for a log; returns the HTML path.

    ``data`` (:class:`tools.analysis.logdata.LogData`), ``summary`` and ``dense`` (the dense
    relative trajectory after the approach) are what ``epg run`` already has; each missing one
    is read or computed here (the summary from ``summary.json`` when it is newer than the log).
    Without matplotlib the page holds the tables and a note, and a line goes to stderr.
    """
    from tools.analysis import logdata

    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = data if data is not None else logdata.load(str(log_path))
    summary = summary if summary is not None else summary_for(str(log_path), data)
    if dense is None:
        from tools.analysis.summary import dense_for

        dense = dense_for(data)
    s = series(data, dense)
    notes = []
    try:
        images = plot_all(s, out, summary)
    except ReportUnavailable as exc:
        images = []
        notes.append(str(exc))
        print(f"epg report: {exc}", file=sys.stderr)
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>EP-Gemini report: {html.escape(s.scenario_name)}</title>",
        "<style>body{font-family:sans-serif;margin:2em;max-width:1200px}table{border-collapse:collapse;"
        "margin:1em 0}td,th{border:1px solid #bbb;padding:4px 10px;text-align:left}th{background:#eee}"
        "img{max-width:100%;border:1px solid #ddd;margin:0.5em 0}.note{color:#a00}</style></head><body>",
        f"<h1>EP-Gemini run report: {html.escape(s.scenario_name)}</h1>",
        f"<p>log <code>{html.escape(str(log_path))}</code>; epoch {ns_to_iso(s.epoch_ns)}"
        + (f", end {ns_to_iso(s.end_ns)}" if s.end_ns else "") + "</p>",
    ]
    parts += [f"<p class='note'>{html.escape(n)}</p>" for n in notes]
    parts.append("<h2>This run beside the paper (AAS 23-296)</h2>")
    parts.append(_table(_paper_rows(summary), ("figure", "this run", "paper")))
    parts.append("<h2>Summary</h2>")
    parts.append("<p>(summary.json, tools.analysis.summary; safety figures from the dense truth: "
                 + html.escape(str(summary.get("safety_method", "no proximity phase reached"))) + ")</p>")
    parts.append(_table([(k, _fmt(v)) for k, v in summary.items()], ("quantity", "value")))
    if s.phase_changes:
        parts.append("<h2>Phase changes</h2>")
        parts.append(_table([(ns_to_iso(t), f"{(t - s.epoch_ns) / NS_PER_DAY:.2f}", a, b, r)
                             for t, a, b, r in s.phase_changes], ("time", "day", "from", "to", "reason")))
    log_mtime = pathlib.Path(log_path).stat().st_mtime
    for loss in (out / "thrust_loss.png", pathlib.Path(log_path).with_name("thrust_loss.png")):
        if images and loss.is_file() and loss.stat().st_mtime >= log_mtime:  # epg safety / epg run, for this log
            images.append(("Permanent thrust loss: minimum range and separation over the next days (epg safety)", loss))
            break
    for caption, path in images:
        b64 = base64.b64encode(path.read_bytes()).decode()
        parts.append(f"<h2>{html.escape(caption)}</h2><img alt='{html.escape(caption)}' "
                     f"src='data:image/png;base64,{b64}'>")
    parts.append("</body></html>")
    page = out / "report.html"
    page.write_text("\n".join(parts), encoding="utf-8")
    return page


# ------------------------------------------------------------------------------ Foxglove
FOXGLOVE_POSE_TOPIC = "/foxglove/relative_pose"
FOXGLOVE_PATH_TOPIC = "/foxglove/relative_trajectory"
FOXGLOVE_FRAME = "target_rsw"


def _foxglove_messages_module():
    """The Foxglove SDK's well-known message types. The SDK serves their schemas as protobuf
    only (``PoseInFrame.get_schema()``: encoding ``protobuf``, a FileDescriptorSet; no JSON
    Schema), so the two channels are protobuf, schema and encoding both from the SDK."""
    try:
        from foxglove import messages
    except ImportError:
        raise ValueError("the Foxglove copy needs the Foxglove SDK: pip install -e '.[foxglove]'") from None
    return messages


TRAIL_NS = NS_PER_DAY // 2
PATH_EVERY_NS = 3600 * 10**9


def foxglove_messages(log_path: str, trail_ns: int = TRAIL_NS, path_every_ns: int = PATH_EVERY_NS):
    """(topic, log_ns, protobuf bytes) of the Foxglove channels: per RelativeStateMsg the
    chaser's pose (position = chaser - target in the target RSW frame, metres: x = R, y = S,
    z = W; identity orientation), and every ``path_every_ns`` the trajectory over the last
    ``trail_ns`` (a trail, so the copy stays a few times the size of the log). Messages are
    built and encoded by the Foxglove SDK (``foxglove.messages``)."""
    from collections import deque

    from interfaces import codec
    from tools.runtime.mcap_io import iter_raw

    fm = _foxglove_messages_module()
    identity = fm.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
    trail: deque = deque()
    last_path = None
    for topic, payload, log_ns, _ in iter_raw(log_path, [topics.RELATIVE]):
        msg, _, _ = codec.decode(topic, payload)
        ts = fm.Timestamp(sec=msg.t_ns // 10**9, nsec=msg.t_ns % 10**9)
        r = msg.r_chaser_target_rsw_m
        trail.append((msg.t_ns, fm.Pose(position=fm.Vector3(x=r[0], y=r[1], z=r[2]), orientation=identity)))
        while trail[0][0] < msg.t_ns - trail_ns:
            trail.popleft()
        yield FOXGLOVE_POSE_TOPIC, log_ns, fm.PoseInFrame(timestamp=ts, frame_id=FOXGLOVE_FRAME,
                                                          pose=trail[-1][1]).encode()
        if last_path is not None and msg.t_ns - last_path < path_every_ns:
            continue
        last_path = msg.t_ns
        yield FOXGLOVE_PATH_TOPIC, log_ns, fm.PosesInFrame(timestamp=ts, frame_id=FOXGLOVE_FRAME,
                                                           poses=[p for _, p in trail]).encode()


def write_foxglove(log_path: str, out_path: str, trail_ns: int = TRAIL_NS) -> dict:
    """Copy of the log (every channel, manifest) plus the Foxglove channels; returns counts.

    MCAP writing goes through :class:`tools.runtime.mcap_io.McapLogWriter` (the one MCAP module);
    the Foxglove channels are protobuf with the SDK's ``foxglove.*`` schemas.
    """
    import heapq

    from tools.runtime.mcap_io import iter_raw, read_metadata

    meta = read_metadata(log_path)
    if pathlib.Path(out_path).resolve() == pathlib.Path(log_path).resolve():
        raise ValueError("the Foxglove copy must not overwrite the log")
    from tools.runtime.mcap_io import McapLogWriter

    w = McapLogWriter(str(out_path), meta.get("manifest"))
    for name, data in meta.items():
        if name != "manifest":
            w.add_metadata(name, data)
    fm = _foxglove_messages_module()
    fox_ids = {}
    for topic, cls in ((FOXGLOVE_POSE_TOPIC, fm.PoseInFrame), (FOXGLOVE_PATH_TOPIC, fm.PosesInFrame)):
        schema = cls.get_schema()
        fox_ids[topic] = w.add_channel(topic, schema.name, schema.encoding, bytes(schema.data), "protobuf")
    n_fox = 0
    base = ((log_ns, 0, topic, payload) for topic, payload, log_ns, _ in iter_raw(log_path))
    fox = ((log_ns, 1, topic, payload) for topic, log_ns, payload in foxglove_messages(log_path, trail_ns))
    for log_ns, kind, topic, payload in heapq.merge(base, fox, key=lambda e: (e[0], e[1])):
        if kind == 0:
            w.write(topic, payload, log_ns)  # keep the recorded log time
        else:
            w.write_json(fox_ids[topic], log_ns, payload, n_fox)
            n_fox += 1
    w.close()
    return {"copied": sum(w.counts.values()), "foxglove": n_fox}
