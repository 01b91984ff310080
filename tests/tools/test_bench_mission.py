"""`epg bench mission` (issue 12) gives every process's CPU and the split in both modes.

A short mission (0.3 simulated days) through the real command: the zenoh mode's children
end through ``tools.cli.exit_past_zenoh``, and their timers dump at exit; once they did not
(os._exit skipped atexit) and the bench died with KeyError 'sim'."""
import json
import subprocess
import sys


def test_bench_mission_reports_each_process_and_the_split_in_both_modes(tmp_path):
    p = subprocess.run([sys.executable, "-m", "tools.cli", "bench", "mission", "--days", "0.3", "--json"],
                       capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    text = p.stdout
    figures = json.loads(text[text.index("{"):])
    flat = json.dumps(figures)
    for process in ("sim", "flight", "ground", "recorder"):
        assert f"CPU s, {process}" in flat, process
    for part in ("truth", "flight", "ground", "codec", "transport", "recorder"):
        assert f"in-process: split CPU s, {part}" in flat and f"zenoh: split CPU s, {part}" in flat, part
    assert "zenoh / in-process loop ratio" in flat
    assert "zenoh / in-process loop ratio, median of the pairs" in flat
    # walls from plain runs, the split from a timed run of its own (its loop printed beside)
    assert "in-process: timed run (for the split): loop wall s / CPU s" in flat
    assert "zenoh: timed run (for the split): loop wall s / CPU s" in flat


def test_pair_ratios_pair_run_k_of_each_mode():
    """The ratio of each back-to-back pair, not of the two fastest runs (which may come from
    minutes of different machine speed)."""
    from tools.bench.mission import pair_ratios
    assert pair_ratios([10.0, 20.0], [12.0, 22.0]) == [1.2, 1.1]
    assert pair_ratios([0.0, 10.0], [5.0, 15.0]) == [1.5]   # a zero loop (no grant) is no pair
