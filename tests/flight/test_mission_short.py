"""Short closed-loop mission with the real truth simulator and ground: in-process, and over
zenoh with the real processes and faked (simulated) time (`epg run SCENARIO`).

The chaser separates with no Delta a and no Delta e, so after a short commissioning it is
already "at the end of the approach": the controller must fly the ellipse setup (i_cor,
e_cor, centring) and reach the paper's relative elements, every firing rule holding:
ellipse 2a de x 4a de x 2a di = 13.9 x 27.7 x 4.8 km peak-to-peak for de = 0.001, di = 0.02 deg.
"""
import copy
import math
import subprocess
import sys

import pytest
import yaml

from interfaces.scenario import Scenario, default_path, load


def _short_data() -> dict:
    d = copy.deepcopy(load(default_path()).data)
    d["scenario"]["duration_days"] = 3.0
    d["chaser"]["separation"] = {"delta_a_km": 0.0, "delta_e": 0.0}
    d["flight"]["commissioning_days"] = 0.3
    d["force_model"]["gravity"]["degree"] = d["force_model"]["gravity"]["order"] = 8
    return d


@pytest.fixture(scope="module", params=["in-process", "zenoh"])
def run(request, tmp_path_factory):
    from tools.summary import compute_summary

    out = tmp_path_factory.mktemp("short")
    if request.param == "in-process":
        from tools.inprocess import run_in_process

        base = load(default_path())
        run_in_process(Scenario(base.path, base.text, _short_data(), "mission"), out)
    else:
        path = out / "short.yaml"
        path.write_text(yaml.safe_dump(_short_data(), sort_keys=False))
        p = subprocess.run([sys.executable, "-m", "tools.cli", "run", str(path), "--out", str(out), "--no-report",
                            "--quiet"], capture_output=True, text=True, cwd=out, timeout=600)
        assert p.returncode == 0, p.stderr
    return compute_summary(str(out / "log.mcap"))


def test_ellipse_is_established_with_the_rules_kept(run):
    s = run
    assert s["ellipse_established"], s
    assert s["max_burn_s"] <= 900.0
    assert s["min_gap_between_burns_s"] >= 95.6 * 60          # one full orbit of charging
    assert s["min_soc"] >= 0.3
    assert s["burns_refused"] == 0 and s["tc_rejected"] == 0


def test_ellipse_size_matches_the_desired_relative_elements(run):
    a = 6922.5
    ideal = {"radial": 2 * a * 0.001, "along_track": 4 * a * 0.001, "cross_track": 2 * a * math.radians(0.02)}
    got = run["ellipse_km"]
    assert got is not None
    for k, v in ideal.items():
        assert got[k] == pytest.approx(v, rel=0.2), (k, got)
