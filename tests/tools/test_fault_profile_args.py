"""`--faults PROFILE` with a bad profile file: one line naming the file and the problem, exit 2
(the scenario loader's own checks, not a YAML traceback or a silent last-key-wins)."""
import subprocess
import sys

import pytest

CASES = {
    "unclosed": (b"faults: [ {kind: misfire, probability: 0.1}\n", "not valid YAML (line 2)"),
    "duplicate": (b"faults:\n  - {kind: misfire, probability: 0.1}\nfaults: []\n", "faults: duplicate key (lines 1 and 3)"),
    "binary": (b"\xff\xfe\x00", "not UTF-8 text"),
    "wrong_section": (b"flight: {}\n", "a fault profile holds only faults: and/or dispersions:"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_bad_fault_profile_is_one_line_and_exit_2(tmp_path, case):
    body, expected = CASES[case]
    prof = tmp_path / f"{case}.yaml"
    prof.write_bytes(body)
    p = subprocess.run([sys.executable, "-m", "tools.cli", "run", "short_setup", "--faults", str(prof), "--in-process",
                        "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("epg run: error: ") and str(prof) in lines[0], p.stderr
    assert expected in lines[0]
    assert not (tmp_path / "out").exists()
