"""tools.analysis.campaign_report on hand-made rows: success, percentiles, sensitivity ranking, the page."""
import numpy as np
import pytest

from tools.analysis import campaign_report as cr


def _rows(n=200, seed=0):
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(n):
        x, y = rng.uniform(0.02, 0.04), rng.uniform(70, 250)
        rows.append({"index": k, "seed": k, "status": "ok", "ellipse_established": k % 50 != 0, "rules_kept": True,
                     "drawn.chaser.drag_area_m2": x, "drawn.force_model.drag.f107_f107a_sfu": y,
                     "rpo_dv_mps": 8.0 + 100.0 * (x - 0.03) ** 3 * 1e4, "rpo_days": 27.0 + rng.normal(),
                     "wall_s": 60.0, "reproduce": f"epg run x --seed 0 --campaign-index {k}"})
    rows.append({"index": n, "seed": n, "status": "failed", "error": "RuntimeError: boom", "wall_s": 1.0,
                 "reproduce": "epg run x"})
    return rows


def test_success_rate_counts_failed_runs_and_missing_ellipses():
    rows = _rows()
    assert sum(cr.success(r) for r in rows) == 200 - 4
    line = cr.headline_table(rows, 3600.0)[0]
    assert "196/201 = 97.5 %" in line and "1 failed/crashed" in line


def test_percentiles_are_numpys_over_the_flown_runs():
    rows = _rows()
    dv = [r["rpo_dv_mps"] for r in rows if r["status"] == "ok"]
    assert cr.pct(rows, "rpo_dv_mps", 95) == pytest.approx(np.percentile(dv, 95))


def test_a_monotonic_dependence_ranks_first_with_rho_one():
    (key, rho), *rest = cr.sensitivities(_rows())
    assert key == "chaser.drag_area_m2" and rho["rpo_dv_mps"] == pytest.approx(1.0)
    assert abs(dict(rest)["force_model.drag.f107_f107a_sfu"]["rpo_dv_mps"]) < 0.2   # independent draw


def test_the_page_lists_the_worst_runs_with_their_command(tmp_path):
    rows = _rows(30)
    page = cr.write_campaign_report(tmp_path, rows, {"scenario_arg": "x", "seed": 0, "faults": None}, 100.0)
    text = page.read_text()
    assert "RuntimeError: boom" in text and "--campaign-index 0" in text
    assert text.index("RuntimeError: boom") < text.index("--campaign-index 0")   # the failed run is the worst
