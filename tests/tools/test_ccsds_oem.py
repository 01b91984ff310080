"""`epg export oem`: the logged truth as a CCSDS OEM, read back with the CCSDS library."""
import numpy as np
import pytest

from interfaces import topics
from tools.cli import main
from tools.runtime.mcap_io import McapLogWriter, iter_raw, read_messages, read_metadata

nd = pytest.importorskip("ccsds_ndm", reason="optional extra [ccsds] (ccsds-ndm-py) not installed")


@pytest.fixture(scope="module")
def log(default_run) -> str:
    return default_run(0.5, "oem")


@pytest.mark.parametrize("spacecraft", ["chaser", "target"])
def test_oem_read_back_by_the_library_holds_the_logged_truth(log, tmp_path, spacecraft):
    out = tmp_path / f"{spacecraft}.oem"
    assert main(["export", "oem", log, "--spacecraft", spacecraft, "--out", str(out)]) == 0
    oem = nd.Oem.from_file(str(out))              # the library parses (and validates) the KVN
    assert len(oem.segments) == 1
    meta = oem.segments[0].metadata
    assert (meta.ref_frame, meta.time_system, meta.center_name) == ("GCRF", "UTC", "EARTH")
    truth = [m for _, m, _ in read_messages(log, [topics.TRUTH[spacecraft]])]
    data = oem.segments[0].data
    assert data.state_vector_epochs == [f"{_iso(m.t_ns)}" for m in truth]
    xyz = np.asarray(data.state_vector_numpy) * 1e3   # km, km/s -> m, m/s
    r = np.array([m.r_gcrf_m for m in truth])
    v = np.array([m.v_gcrf_m_s for m in truth])
    # km with 17 significant digits: the round trip loses at most a few ulp (~1e-9 m of 7e6 m)
    np.testing.assert_allclose(xyz[:, :3], r, rtol=0, atol=1e-8)
    np.testing.assert_allclose(xyz[:, 3:6], v, rtol=0, atol=1e-11)
    assert meta.start_time == _iso(truth[0].t_ns) and meta.stop_time == _iso(truth[-1].t_ns)
    assert len(truth) == 0.5 * 86400 / 600 + 1   # the truth-log grid of a half day


def _iso(t_ns: int) -> str:
    import datetime as dt

    s, ns = divmod(t_ns, 10**9)
    return dt.datetime.fromtimestamp(s, dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S") + f".{ns:09d}"


def test_bad_input_is_one_line_and_exit_2(log, tmp_path, capsys):
    assert main(["export", "oem", str(tmp_path / "missing.mcap"), "--spacecraft", "chaser"]) == 2
    bare = tmp_path / "bare.mcap"
    w = McapLogWriter(str(bare), read_metadata(log).get("manifest"))
    for t, p, _, _ in iter_raw(log, [topics.CLOCK]):
        w.write(t, p)
    w.close()
    assert main(["export", "oem", str(bare), "--spacecraft", "target"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "no truth states of the target" in err[1]
