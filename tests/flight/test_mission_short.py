"""Short closed-loop mission with the real truth simulator and ground: in-process, and over
zenoh with the real processes and faked (simulated) time (`epg run SCENARIO`).

The chaser separates with no Delta a and no Delta e, so after a short commissioning it is
already "at the end of the approach": the controller must fly the ellipse setup (i_cor,
e_cor, centring) and reach the paper's relative elements, every firing rule holding:
ellipse 2a de x 4a de x 2a di = 13.9 x 27.7 x 4.8 km peak-to-peak for de = 0.001, di = 0.02 deg.
"""
import math
import pathlib
import subprocess
import sys

import pytest

from interfaces.scenario import load

SHORT = pathlib.Path(__file__).resolve().parents[2] / "scenarios" / "short_setup.yaml"


@pytest.fixture(scope="module", params=["in-process", "zenoh"])
def run(request, tmp_path_factory):
    from tools.runtime.mcap_io import read_messages
    from tools.analysis.summary import compute_summary

    out = tmp_path_factory.mktemp("short")
    if request.param == "in-process":
        from tools.runtime.inprocess import run_in_process

        run_in_process(load(SHORT), out)
    else:
        p = subprocess.run([sys.executable, "-m", "tools.cli", "run", str(SHORT), "--out", str(out), "--no-report",
                            "--quiet"], capture_output=True, text=True, cwd=out, timeout=600)
        assert p.returncode == 0, p.stderr
    telemetry = [m for _, m, _ in read_messages(str(out / "log.mcap"), ["epg/flight/telemetry"])]
    return compute_summary(str(out / "log.mcap")), telemetry


def test_ellipse_is_established_with_the_rules_kept(run):
    s, _ = run
    assert s["ellipse_established"], s
    assert s["max_burn_s"] <= 900.0
    assert s["min_gap_between_burns_s"] >= 95.6 * 60          # one full orbit of charging
    assert s["min_soc"] >= 0.3
    assert s["burns_refused"] == 0 and s["tc_rejected"] == 0


def test_ellipse_size_matches_the_desired_relative_elements(run):
    a = 6922.5
    ideal = {"radial": 2 * a * 0.001, "along_track": 4 * a * 0.001, "cross_track": 2 * a * math.radians(0.02)}
    got = run[0]["ellipse_km"]
    assert got is not None
    for k, v in ideal.items():
        assert got[k] == pytest.approx(v, rel=0.2), (k, got)


def test_relative_mean_elements_reach_the_paper_targets(run):
    """The onboard Delta OE at the end equal the scenario's desired values (paper: 0.001, 0.02 deg)."""
    _, telemetry = run
    des = load(SHORT).config.flight.desired
    last = telemetry[-1]
    assert last.phase == "circumnavigation"
    assert math.hypot(last.delta_ex, last.delta_ey) == pytest.approx(des["delta_e"], abs=1e-4)
    assert math.degrees(last.delta_i_rad) == pytest.approx(des["delta_i_deg"], abs=0.002)
    assert abs(math.degrees(last.delta_raan_rad)) < 0.005
    # Delta a is held at the drift-free value (~ -7 m for 0.02 deg of Delta i): tens of metres at most
    assert abs(last.delta_a_m) < 30.0
