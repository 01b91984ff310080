"""A run recorded into memory (a campaign run whose log is not kept) gives what its log file would.

The recorder's MemoryLogWriter keeps the summary's topics in memory instead of writing an MCAP
file; the metadata, every kept payload (bit for bit, in recorded order), the per-topic counts
and so the summary must be those read back from the file of the same run.
"""
import pytest

from interfaces import scenario
from tools.analysis import logdata
from tools.analysis.summary import compute_summary
from tools.runtime.inprocess import run_in_process
from tools.runtime.mcap_io import read_log

ROOT = scenario.default_path().parent


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    sc = scenario.load(ROOT / "short_setup.yaml").with_overrides(days=0.6)
    fdir = tmp_path_factory.mktemp("file")
    f = run_in_process(sc, fdir)
    f["log_path"] = str(fdir / "log.mcap")
    out = tmp_path_factory.mktemp("memory")
    m = run_in_process(sc, out, memory_topics=logdata.TOPICS)
    return f, m, out


def _no_wall(meta):
    return {k: {kk: vv for kk, vv in v.items() if kk != "wall_s"} for k, v in meta.items()}


def test_memory_run_writes_no_file_and_keeps_the_count_check(both):
    f, m, out = both
    assert not (out / "log.mcap").exists()
    assert m["count_check"] == f["count_check"] and m["count_check"]["ok"]


def test_memory_parts_are_what_the_log_file_reads_back(both):
    f, m, _ = both
    meta, raw, counts = m["log_parts"]
    fmeta, fraw, fcounts = read_log(f["log_path"], list(logdata.TOPICS))
    assert raw == fraw                       # same payload bytes, same order, per topic
    assert all(raw[t] for t in logdata.TOPICS[:2])   # both truths kept
    assert counts == fcounts
    assert _no_wall(meta) == _no_wall(fmeta)


def test_memory_summary_equals_the_file_summary(both):
    f, m, _ = both
    a = compute_summary(f["log_path"])
    b = compute_summary(None, data=logdata.from_parts(*m["log_parts"]))
    a.pop("wall_s"), b.pop("wall_s")
    assert a == b and a["messages"] > 0
