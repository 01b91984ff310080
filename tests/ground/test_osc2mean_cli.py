"""`epg osc2mean` command: output columns, values, help text and bad-input exit codes."""
import csv

import numpy as np
import pytest

from ground import mean_elements as me
from tools.cli import main


def _write_states(path, n=5):
    mean = me.MeanElements(np.full(n, 6922.5e3), np.full(n, 8e-4), np.full(n, 3e-4), np.full(n, np.radians(35.0)),
                           np.linspace(0, 1, n), np.linspace(0, 3, n))
    r, v = me.mean_to_osculating(mean)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps"])
        for k in range(n):
            w.writerow([60.0 * k, *r[k], *v[k]])
    return mean


def test_convert(tmp_path):
    mean = _write_states(tmp_path / "in.csv")
    assert main(["osc2mean", str(tmp_path / "in.csv"), str(tmp_path / "out.csv")]) == 0
    with open(tmp_path / "out.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["t_s", "a_m", "e", "i_deg", "raan_deg", "argp_deg", "M_deg", "u_deg", "ex", "ey"]
    a = np.array([float(r["a_m"]) for r in rows])
    np.testing.assert_allclose(a, mean.a_m, rtol=1e-12)
    np.testing.assert_allclose([float(r["i_deg"]) for r in rows], 35.0, atol=1e-9)
    du = np.array([float(r["u_deg"]) for r in rows]) - np.degrees(np.linspace(0, 3, 5))
    np.testing.assert_allclose((du + 180.0) % 360.0 - 180.0, 0.0, atol=1e-8)


def test_help_names_theory(capsys):
    with pytest.raises(SystemExit):
        main(["osc2mean", "--help"])
    assert "Eckstein-Hechler" in capsys.readouterr().out


@pytest.mark.parametrize("content", ["", "a,b\n1,2\n", "t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps\n1,2,x,4,5,6,7\n",
                                     "t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps\n", "t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps\n0,nan,0,0,0,0,0\n",
                                     "t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps\n0,7e6,0,0,0,7.5e3,0\n"])
def test_bad_input_exit_2(tmp_path, capsys, content):
    p = tmp_path / "bad.csv"
    p.write_text(content)
    assert main(["osc2mean", str(p), str(tmp_path / "out.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("epg osc2mean: error:") and "\n" not in err


def test_missing_file(tmp_path, capsys):
    assert main(["osc2mean", str(tmp_path / "nope.csv"), str(tmp_path / "out.csv")]) == 2
