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
    mission = figures["mission"]
    assert mission["in-process: grants"] == mission["zenoh: grants"] > 0   # the same lockstep in both modes
    assert "zenoh loop wall beyond the in-process loop, per grant ms" in flat
    assert "warm-up run" in flat            # (a fresh clone compiles its kernels there, not in a measured run)
    for key in ("host speed: a Python loop of 10^7 additions, s, before the runs", "host speed: the same, after the runs"):
        alone, per_core = (float(x.split()[0]) for x in mission[key].split(", "))
        assert 0 < alone < 60 and 0 < per_core < 60    # so that benches on different hours compare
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


def test_per_grant_cost_is_the_loops_difference_over_the_grants():
    from tools.bench.mission import per_grant_beyond_ms
    assert per_grant_beyond_ms(14.0, 20.0, 6000) == 1.0
    assert per_grant_beyond_ms(14.0, 20.0, 0) is None


def test_bad_bench_arguments_fail_in_one_line():
    """Bad --days/--repeat/--runs/--hogs are refused before any run starts (a negative
    --days used to start the in-process run and end in a RuntimeError traceback)."""
    for bad, what in ((["--days", "-1"], "--days"), (["--repeat", "0"], "--repeat"),
                      (["--repeat", "x"], "--repeat"), (["--runs", "0"], "--runs"), (["--hogs", "-2"], "--hogs")):
        p = subprocess.run([sys.executable, "-m", "tools.cli", "bench", "mission", *bad],
                           capture_output=True, text=True, timeout=120)
        assert p.returncode == 2, (bad, p.stderr)
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and what in lines[0] and "Traceback" not in p.stderr, (bad, p.stderr)


def test_a_failed_child_run_is_one_line_naming_it(monkeypatch, capsys):
    """A child `epg run` that fails (the warm-up or a measured run): the benchmark stops with
    exit code 1 and one line that names the run and quotes the child's own last line, not a
    traceback."""
    from tools.bench import mission
    from tools.cli import main

    real_run = subprocess.run
    for failing, named in (("warm-up", "warm-up run"), ("in-process-0", "in-process run")):
        def run(cmd, failing=failing, **kw):
            if not any(failing in str(c) for c in cmd):
                return real_run(cmd, **kw)
            return subprocess.CompletedProcess(cmd, 3, "", "Traceback (most recent call last):\n  ...\n"
                                                           "epg run: the disk is full")
        monkeypatch.setattr(mission.subprocess, "run", run)
        assert main(["bench", "mission", "--days", "0.3"]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1, err
        assert named in err[0] and "exit code 3" in err[0] and "the disk is full" in err[0], err
