"""Named benchmarks for `epg bench NAME`.

Each module here defines ``NAME`` (str), ``HELP`` (one line) and ``run(args) -> dict``
returning its figures (printed by the command). Discovery is automatic.
"""
import contextlib
import pathlib
import tempfile


@contextlib.contextmanager
def in_process_run(days: float, subdir: str = "", command_line: list[str] | None = None):
    """Run the default scenario (``interfaces.scenario.default_path()``) for its first ``days`` days in
    this process, in a temporary directory; yields ``(scenario, tmp, facts)`` with the log at
    ``tmp / subdir / "log.mcap"`` and ``facts`` what ``run_in_process`` returns. The directory goes on exit."""
    from interfaces import scenario
    from tools.runtime.inprocess import run_in_process

    sc = scenario.load(scenario.default_path()).with_overrides(days=days)
    with tempfile.TemporaryDirectory() as tmp:
        facts = run_in_process(sc, pathlib.Path(tmp) / subdir, command_line)
        yield sc, pathlib.Path(tmp), facts


class BenchFailed(RuntimeError):
    """A benchmark could not measure (a child run failed): ``epg bench`` prints it in one line."""
