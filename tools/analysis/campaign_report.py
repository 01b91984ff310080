"""Campaign results: figures of N runs, sensitivities, and DIR/campaign.html with PNGs (issue 11).

Input: the result rows of ``tools.runtime.campaign`` (one dict per run: index, seed,
status, ``drawn.<key>`` values, flattened summary figures). Outputs:

* :func:`headline_table`: success rate (status ok, ellipse established, firing rules kept),
  ΔV and RPO duration p50/p95, wall time and runs per hour, and the drawn values that move
  ΔV or RPO most (|Spearman rank correlation|, scipy);
* :func:`write_campaign_report`: ``success.png``, ``distributions.png`` (histogram and
  empirical CDF of ΔV, RPO, ellipse R/A/C, min √(R² + W²) after the approach, min SoC,
  firings), ``sensitivity.png`` (scatter of ΔV and RPO against the most influential drawn
  values), and ``campaign.html`` embedding them with the worst runs and their reproduce
  commands. matplotlib is optional (``[report]``): without it the page has the tables.
"""
from __future__ import annotations

import base64
import html
import math
import pathlib

import numpy as np

#: the campaign's ΔV: to the ellipse (the RPO's firings, the paper's and issue 11's figure)
DV_KEY = "rpo_dv_mps"
#: short names of the outcomes in the one-line sensitivity list
OUTCOME_LABELS = {DV_KEY: "ΔV", "rpo_days": "RPO"}
METRICS = ((DV_KEY, "ΔV to the ellipse (m/s)"), ("rpo_days", "RPO duration (d)"),
           ("keeping_dv_mps", "ellipse-keeping ΔV (m/s)"), ("total_dv_mps", "total ΔV (m/s)"),
           ("ellipse_km.radial", "ellipse R (km)"), ("ellipse_km.along_track", "ellipse A (km)"),
           ("ellipse_km.cross_track", "ellipse C (km)"), ("min_rw_separation_km", "min √(R²+W²) after approach (km)"),
           ("min_soc", "min SoC"), ("n_burns", "firings"))


def success(row: dict) -> bool:
    """A successful run: flown to the end, ellipse established, every firing rule kept."""
    return row.get("status") == "ok" and bool(row.get("ellipse_established")) and bool(row.get("rules_kept"))


def values(rows: list[dict], key: str) -> np.ndarray:
    v = [r.get(key) for r in rows if r.get("status") == "ok"]
    return np.array([float(x) for x in v if isinstance(x, (int, float)) and not isinstance(x, bool)
                     and math.isfinite(x)])


def pct(rows: list[dict], key: str, q: float) -> float:
    v = values(rows, key)
    return float(np.percentile(v, q)) if v.size else float("nan")


def sensitivities(rows: list[dict], outcomes=(DV_KEY, "rpo_days")) -> list[tuple[str, dict]]:
    """[(drawn key, {outcome: Spearman rho})], most influential first (runs with both values only)."""
    from scipy.stats import spearmanr

    ok = [r for r in rows if r.get("status") == "ok"]
    keys = sorted({k for r in ok for k in r if k.startswith(("drawn.", "derived."))})
    out = []
    for key in keys:
        rhos = {}
        for o in outcomes:
            pairs = [(r[key], r[o]) for r in ok if isinstance(r.get(key), (int, float)) and isinstance(r.get(o), (int, float))]
            if len(pairs) >= 3:
                x, y = np.array(pairs, dtype=float).T
                if np.ptp(x) > 0 and np.ptp(y) > 0:
                    rhos[o] = float(spearmanr(x, y).statistic)
        if rhos:
            out.append((key.split(".", 1)[1] if key.startswith("drawn.") else key, rhos))
    out.sort(key=lambda kv: -max(abs(v) for v in kv[1].values()))
    return out


def headline_table(rows: list[dict], wall_s: float | None = None) -> list[str]:
    n = len(rows)
    ok = sum(r.get("status") == "ok" for r in rows)
    good = sum(success(r) for r in rows)
    rules = sum(bool(r.get("rules_kept")) for r in rows if r.get("status") == "ok")
    lines = [f"{n} runs: {ok} flown, {n - ok} failed/crashed; success (ellipse, rules kept) {good}/{n} = "
             f"{100.0 * good / max(n, 1):.1f} %; rules kept in {rules}/{ok}",
             f"ΔV to the ellipse p50 {pct(rows, DV_KEY, 50):.2f} / p95 {pct(rows, DV_KEY, 95):.2f} m/s "
             f"(keeping p50 {pct(rows, 'keeping_dv_mps', 50):.2f} m/s); "
             f"RPO p50 {pct(rows, 'rpo_days', 50):.1f} / p95 {pct(rows, 'rpo_days', 95):.1f} d"]
    walls = [r["wall_s"] for r in rows if isinstance(r.get("wall_s"), (int, float))]
    if walls:
        line = f"run wall time mean {np.mean(walls):.1f} s (max {max(walls):.1f} s)"
        if wall_s:
            line += f"; campaign {wall_s / 60:.1f} min wall, {3600.0 * n / wall_s:.1f} runs/hour"
        lines.append(line)
    sens = sensitivities(rows)[:3]
    if sens:
        lines.append("most influential: " + "; ".join(
            f"{k} (" + ", ".join(f"ρ {OUTCOME_LABELS.get(o, o)} {v:+.2f}" for o, v in r.items()) + ")" for k, r in sens))
    return lines


def _png(fig, path: pathlib.Path) -> str:
    fig.savefig(path, dpi=90, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return base64.b64encode(path.read_bytes()).decode()


def _plots(out: pathlib.Path, rows: list[dict]) -> list[tuple[str, str]]:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return []
    imgs = []
    n = len(rows)
    cats = {"success": sum(success(r) for r in rows),
            "no ellipse": sum(r.get("status") == "ok" and not r.get("ellipse_established") for r in rows),
            "rule broken": sum(r.get("status") == "ok" and not r.get("rules_kept") for r in rows),
            "failed/crashed": sum(r.get("status") != "ok" for r in rows)}
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.bar(list(cats), list(cats.values()), color=["tab:green", "tab:orange", "tab:red", "black"])
    ax.set_title(f"outcomes of {n} runs: success rate {100.0 * cats['success'] / max(n, 1):.1f} %")
    ax.set_ylabel("runs")
    imgs.append(("success", _png(fig, out / "success.png")))
    fig, axes = plt.subplots(2, 4, figsize=(16, 7))
    for ax, (key, label) in zip(axes.flat, METRICS):
        v = values(rows, key)
        if not v.size:
            ax.text(0.5, 0.5, "no data", ha="center", transform=ax.transAxes)
            ax.set_title(label)
            continue
        ax.hist(v, bins=min(30, max(5, v.size // 3)), color="tab:blue", alpha=0.6)
        ax.set_xlabel(label)
        ax.set_ylabel("runs")
        ax2 = ax.twinx()
        s = np.sort(v)
        ax2.step(s, np.arange(1, s.size + 1) / s.size, where="post", color="tab:red")
        ax2.set_ylim(0, 1)
        ax2.set_ylabel("CDF")
        ax.set_title(f"{label}: p50 {np.percentile(v, 50):.3g}, p95 {np.percentile(v, 95):.3g}")
    fig.tight_layout()
    imgs.append(("distributions", _png(fig, out / "distributions.png")))
    sens = sensitivities(rows)[:4]
    if sens:
        fig, axes = plt.subplots(2, len(sens), figsize=(4 * len(sens), 7), squeeze=False)
        ok = [r for r in rows if r.get("status") == "ok"]
        for j, (key, rho) in enumerate(sens):
            for i, (o, label) in enumerate(((DV_KEY, "ΔV to the ellipse (m/s)"), ("rpo_days", "RPO (d)"))):
                ax = axes[i][j]
                col = key if key.startswith("derived.") else "drawn." + key
                pts = [(r.get(col), r.get(o), success(r)) for r in ok]
                pts = [p for p in pts if isinstance(p[0], (int, float)) and isinstance(p[1], (int, float))]
                if pts:
                    x, y, s = zip(*pts)
                    ax.scatter(x, y, c=["tab:green" if q else "tab:red" for q in s], s=14)
                ax.set_xlabel(key)
                ax.set_ylabel(label)
                ax.set_title(f"ρ = {rho.get(o, float('nan')):+.2f}")
        fig.tight_layout()
        imgs.append(("sensitivity", _png(fig, out / "sensitivity.png")))
    return imgs


def write_campaign_report(out: pathlib.Path, rows: list[dict], spec: dict, wall_s: float | None = None,
                          n_worst: int = 10) -> pathlib.Path:
    """DIR/campaign.html (+ PNGs): figures, sensitivities, the worst runs and how to re-fly them."""
    from tools.runtime.campaign import worst_rows

    out = pathlib.Path(out)
    imgs = _plots(out, rows)
    esc = html.escape
    stat = "".join(f"<tr><th>{esc(label)}</th><td>{pct(rows, key, 5):.3g}</td><td>{pct(rows, key, 50):.3g}</td>"
                   f"<td>{pct(rows, key, 95):.3g}</td><td>{values(rows, key).size}</td></tr>" for key, label in METRICS)
    sens = "".join(f"<tr><td>{esc(k)}</td>" + "".join(f"<td>{r.get(o, float('nan')):+.2f}</td>"
                                                      for o in (DV_KEY, "rpo_days")) + "</tr>"
                   for k, r in sensitivities(rows))
    worst = "".join(
        f"<tr><td>{r['index']}</td><td>{r.get('seed')}</td><td>{esc(str(r.get('status')))}</td>"
        f"<td>{r.get('ellipse_established')}</td><td>{esc(str(r.get('rules_broken') or r.get('rules_kept')))}</td>"
        f"<td>{_fmt(r.get(DV_KEY))}</td><td>{_fmt(r.get('rpo_days'))}</td>"
        f"<td>{esc(str(r.get('error') or ''))}</td><td><code>{esc(str(r.get('reproduce')))}</code></td>"
        f"<td>{esc(str(r.get('log') or ''))}</td></tr>" for r in worst_rows(rows, n_worst))
    pics = "".join(f'<h2>{esc(name)}</h2><img src="data:image/png;base64,{b64}" style="max-width:100%">'
                   for name, b64 in imgs) or "<p>matplotlib is not installed: no plots (pip install -e '.[report]').</p>"
    page = f"""<!doctype html><html><head><meta charset="utf-8"><title>epg campaign</title>
<style>body{{font-family:sans-serif;margin:2em}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:3px 8px}}</style>
</head><body><h1>Campaign: {esc(spec['scenario_arg'])}{' + ' + esc(spec['faults']) if spec.get('faults') else ''}, seed {spec['seed']}</h1>
<ul>{''.join(f'<li>{esc(line)}</li>' for line in headline_table(rows, wall_s))}</ul>
<h2>figures (runs flown)</h2><table><tr><th></th><th>p5</th><th>p50</th><th>p95</th><th>runs</th></tr>{stat}</table>
<h2>sensitivity (Spearman ρ of the drawn value with the outcome)</h2>
<table><tr><th>drawn value</th><th>ΔV</th><th>RPO</th></tr>{sens}</table>
<h2>worst runs</h2><table><tr><th>run</th><th>seed</th><th>status</th><th>ellipse</th><th>rules</th><th>ΔV (m/s)</th>
<th>RPO (d)</th><th>error</th><th>reproduce</th><th>log</th></tr>{worst}</table>
{pics}</body></html>"""
    path = out / "campaign.html"
    path.write_text(page)
    return path


def _fmt(x) -> str:
    return f"{x:.2f}" if isinstance(x, (int, float)) and not isinstance(x, bool) else "-"
