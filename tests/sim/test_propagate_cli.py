"""`epg propagate`: CSV format and one-line rejections with exit code 2."""
from pathlib import Path

import numpy as np

from tools.cli import main

ROOT = Path(__file__).resolve().parents[2]


def test_writes_gcrf_csv_every_step(tmp_path, capsys):
    out = tmp_path / "states.csv"
    rc = main(["propagate", str(ROOT / "scenarios" / "validation_j2.yaml"), "--days", "0.01",
               "--out", str(out), "--quiet"])
    assert rc == 0
    lines = out.read_text().splitlines()
    assert lines[0] == "t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps"
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert np.allclose(data[:, 0], np.arange(0.0, 864.0 + 1e-9, 60.0)[: data.shape[0]])
    assert data.shape[0] == 15  # 0..840 s every 60 s within 864 s
    assert np.allclose(data[0, 1:4], [6903009.9152534, 362496.2909645, 0.0], atol=1e-6)


def test_bad_key_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    text = (ROOT / "scenarios" / "validation_full.yaml").read_text()
    bad.write_text(text.replace("ap_mode: three_hourly", "ap_mode: hourly"))
    rc = main(["propagate", str(bad), "--days", "1", "--out", str(tmp_path / "x.csv")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert "bad.yaml" in err[0] and "force_model.drag.ap_mode" in err[0]


def test_missing_key_exit_2(tmp_path, capsys):
    bad = tmp_path / "nostate.yaml"
    text = (ROOT / "scenarios" / "validation_j2.yaml").read_text()
    bad.write_text(text.replace("  r_gcrf_m:", "  r_gcrf_typo:"))
    rc = main(["propagate", str(bad), "--days", "1", "--out", str(tmp_path / "x.csv")])
    err = capsys.readouterr().err
    assert rc == 2 and "spacecraft.r_gcrf_typo: unknown key" in err and "r_gcrf_m" in err
