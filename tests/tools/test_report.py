"""tools.analysis.report and `epg report`: plots, HTML page, missing data, Foxglove copy."""
import re

import pytest

from interfaces import topics
from tools.analysis import report
from tools.cli import main
from tools.runtime.mcap_io import McapLogWriter, iter_raw, read_messages, read_metadata, summary_counts

PNGS = {"trajectory_3d", "trajectory_planes", "range", "separation", "delta_oe", "thrust", "delta_v", "soc"}


@pytest.fixture(scope="module")
def log(default_run) -> str:
    return default_run(1.0, "report")


def test_report_writes_every_png_and_one_self_contained_page(log, tmp_path):
    pytest.importorskip("matplotlib")
    page = report.write_report(log, tmp_path)
    assert page == tmp_path / "report.html"
    stems = {p.stem for p in tmp_path.glob("*.png")}
    assert PNGS <= stems
    for p in tmp_path.glob("*.png"):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000
    text = page.read_text()
    assert text.count("data:image/png;base64,") == len(stems)
    assert not re.search(r"src=['\"](?!data:)", text)  # nothing outside the page


def test_the_report_reads_the_log_once_and_tables_the_summary(log, tmp_path):
    s = report.load(log)
    assert len(s.rel_t) == summary_counts(log)[topics.RELATIVE]  # one relative state per truth sample
    assert s.initial_phase() == "commissioning"
    rows = report._paper_rows({"rpo_days": None, "total_dv_mps": 0.0, "ellipse_km": None})
    assert rows[0][1] == "not reached" and rows[2][1] == "not reached"  # a one-day run reaches neither
    marker = {"rpo_days": 12.25, "total_dv_mps": 1.5, "ellipse_km": None, "min_rw_separation_km": 0.123456}
    page = report.write_report(log, tmp_path, summary=marker).read_text()
    assert "12.2 d" in page and "0.123456" in page  # the given summary's figures, not recomputed ones


def test_a_log_without_the_plotted_topics_says_no_data(log, tmp_path):
    pytest.importorskip("matplotlib")
    bare = tmp_path / "bare.mcap"
    w = McapLogWriter(str(bare), read_metadata(log).get("manifest"))
    for t, p, _, _ in iter_raw(log, [topics.CLOCK, topics.RUN_END]):
        w.write(t, p)
    w.close()
    page = report.write_report(str(bare), tmp_path / "out")
    assert PNGS <= {p.stem for p in (tmp_path / "out").glob("*.png")}
    assert "not reached" in page.read_text()


def test_without_matplotlib_the_page_says_so(log, tmp_path, monkeypatch, capsys):
    def missing():
        raise report.ReportUnavailable("matplotlib is not installed: no plots (install it with pip install -e '.[report]')")

    monkeypatch.setattr(report, "_mpl", missing)
    page = report.write_report(log, tmp_path)
    assert "matplotlib is not installed" in page.read_text()
    assert "matplotlib is not installed" in capsys.readouterr().err
    assert not list(tmp_path.glob("*.png"))


def test_phase_lookup_applies_each_change_from_its_time():
    import numpy as np

    s = report.Series(0, 100, np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros(0),
                      [(10, "commissioning", "raan", ""), (20, "raan", "approach", "")], {}, [],
                      np.zeros(0, dtype=np.int64), np.zeros(0), {}, "t")
    assert list(s.phase_at(np.array([0, 9, 10, 19, 20, 99]))) == [
        "commissioning", "commissioning", "raan", "raan", "approach", "approach"]


def _protobuf_class(mcap_path: str, topic: str):
    """The protobuf message class of a channel, built from its MCAP schema (a FileDescriptorSet)."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    from mcap.reader import make_reader

    with open(mcap_path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    ch = next(c for c in summary.channels.values() if c.topic == topic)
    schema = summary.schemas[ch.schema_id]
    assert (schema.encoding, ch.message_encoding) == ("protobuf", "protobuf")
    pool = descriptor_pool.DescriptorPool()
    for f in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def test_cli_report_and_foxglove_copy(log, tmp_path):
    pytest.importorskip("foxglove", reason="optional extra [foxglove] (foxglove-sdk) not installed")
    pytest.importorskip("google.protobuf", reason="protobuf (test extra) not installed")
    fox = tmp_path / "fox.mcap"
    assert main(["report", log, "--out", str(tmp_path / "r"), "--foxglove", str(fox)]) == 0
    assert (tmp_path / "r" / "report.html").is_file()
    counts = summary_counts(str(fox))
    original = summary_counts(log)
    assert {k: v for k, v in counts.items() if not k.startswith("/foxglove/")} == original
    assert counts[report.FOXGLOVE_POSE_TOPIC] == original[topics.RELATIVE]
    assert 0 < counts[report.FOXGLOVE_PATH_TOPIC] <= original[topics.RELATIVE]
    # decode with protobuf itself, from the schema stored in the copy (what Foxglove does)
    pose_cls, path_cls = (_protobuf_class(str(fox), t) for t in (report.FOXGLOVE_POSE_TOPIC, report.FOXGLOVE_PATH_TOPIC))
    rel = [m for _, m, _ in read_messages(log, [topics.RELATIVE])]
    poses = [pose_cls.FromString(p) for _, p, _, _ in iter_raw(str(fox), [report.FOXGLOVE_POSE_TOPIC])]
    for m, p in zip(rel, poses):
        assert p.frame_id == "target_rsw" and p.timestamp.seconds * 10**9 + p.timestamp.nanos == m.t_ns
        assert (p.pose.position.x, p.pose.position.y, p.pose.position.z) == m.r_chaser_target_rsw_m
        assert p.pose.orientation.w == 1.0
    path = path_cls.FromString(next(p for _, p, _, _ in iter_raw(str(fox), [report.FOXGLOVE_PATH_TOPIC])))
    assert path.frame_id == "target_rsw" and path.poses[0].position.x == rel[0].r_chaser_target_rsw_m[0]
    assert read_metadata(str(fox))["manifest"] == read_metadata(log)["manifest"]
    assert main(["report", log, "--no-plots", "--foxglove", log]) == 2  # never overwrites the log
