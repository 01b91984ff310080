"""Shared by the tools tests: a short in-process run of the default scenario."""
import pytest

from interfaces.scenario import default_path, load


@pytest.fixture(scope="session")
def default_run(tmp_path_factory):
    """``default_run(days, name)``: log path of the default scenario over ``days``
    (in-process, a fixed test key)."""
    from tools.runtime.inprocess import run_in_process

    def run(days: float, name: str) -> str:
        with pytest.MonkeyPatch.context() as mp:
            mp.setenv("EPG_UPLINK_KEY", "7c" * 32)
            out = tmp_path_factory.mktemp(name)
            run_in_process(load(default_path()).with_overrides(days=days), out, ["pytest"])
        return str(out / "log.mcap")
    return run
