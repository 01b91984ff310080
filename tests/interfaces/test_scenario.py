"""Scenario validation: every key checked, one clear line naming key and file, exit code 2."""
import pathlib
import subprocess
import sys

import pytest

from interfaces import scenario as sc

ROOT = pathlib.Path(__file__).resolve().parents[2]
DEFAULT = (ROOT / "scenarios" / "ep_gemini.yaml").read_text()


@pytest.mark.parametrize("name", ["ep_gemini", "validation_full", "validation_j2"])
def test_shipped_scenarios_load(name):
    s = sc.load(ROOT / "scenarios" / f"{name}.yaml")
    assert s.epoch_ns == 1717200000000000000  # 2024-06-01T00:00:00Z, the paper's mission epoch


def test_default_scenario_holds_the_corrected_paper_values():
    d = sc.load(ROOT / "scenarios" / "ep_gemini.yaml").data
    th = d["chaser"]["thruster"]
    assert th["thrust_n"] == pytest.approx(6e-3)  # 6 mN, not 6 uN
    assert th["total_impulse_n_s"] / d["chaser"]["mass_kg"] == pytest.approx(67.5)  # paper: dV_max = 67.5 m/s
    assert d["target"]["initial_elements"]["e"] == pytest.approx(0.0019)
    assert d["flight"]["desired"]["delta_e"] == pytest.approx(0.001)
    assert d["flight"]["desired"]["delta_i_deg"] == pytest.approx(0.02)
    assert th["max_firing_s"] == 900.0


@pytest.mark.parametrize("old,new,expect", [
    ("thrust_n: 0.006", "thrust_n: -0.006", "chaser.thruster.thrust_n: must be > 0"),
    ("isp_s: 100.0", "isp_sec: 100.0", "chaser.thruster.isp_sec: unknown key"),
    ("mode: cadence", "mode: sometimes", "ground.contacts.mode: must be one of"),
    ("seed: 1", "seed: one", "scenario.seed: must be an integer"),
    ("e: 0.0019", "e: 1.5", "target.initial_elements.e: must be < 0.1"),
    ("rate_s: 60.0", "rate_s: 1.0e+14", "gnss.rate_s: must be <= 86400"),
    ("epoch_utc: \"2024-06-01T00:00:00Z\"", "epoch_utc: \"June first\"", "scenario.epoch_utc: must be an ISO-8601"),
])
def test_bad_values_give_one_line_naming_file_and_key(old, new, expect):
    assert old in DEFAULT
    with pytest.raises(sc.ScenarioError) as err:
        sc.parse(DEFAULT.replace(old, new, 1), "bad.yaml")
    text = str(err.value)
    assert text.startswith("bad.yaml: ") and expect in text and "\n" not in text


def test_cli_exits_2_with_one_line_and_no_traceback(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(DEFAULT.replace("cd: 2.2", "cd: fast", 1))
    p = subprocess.run([sys.executable, "-m", "tools.cli", "run", str(bad), "--in-process"], capture_output=True,
                       text=True, cwd=tmp_path, timeout=60)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and str(bad) in lines[0] and "target.cd" in lines[0]


def test_missing_file_is_exit_2(tmp_path):
    p = subprocess.run([sys.executable, "-m", "tools.cli", "run", str(tmp_path / "nope.yaml")], capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 2 and "no such scenario" in p.stderr
