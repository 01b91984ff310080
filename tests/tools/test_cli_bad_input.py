"""Bad input on the command line (issue 9, "bad input that gets through"): every case is refused
before any work with exit code 2 and one line on stderr naming what is wrong; no traceback.

Each case runs the real ``epg`` entry point in a subprocess (``python -m tools.cli``).
"""
import os
import pathlib
import subprocess
import sys

import pytest

from interfaces import keys

ROOT = pathlib.Path(__file__).resolve().parents[2]
DEFAULT = (ROOT / "scenarios" / "ep_gemini.yaml").read_text()
J2 = str(ROOT / "scenarios" / "validation_j2.yaml")
DEEP = "[" * 50_000 + "]" * 50_000


def _files(tmp: pathlib.Path) -> None:
    (tmp / "latin1.yaml").write_bytes(DEFAULT.replace("Lin, Kong", "Lin, K\xf6ng").encode("latin-1"))
    (tmp / "deep.yaml").write_text(DEEP)
    (tmp / "huge.yaml").write_text(DEFAULT + "# padding\n" * 120_000)
    (tmp / "dup.yaml").write_text(DEFAULT.replace("thrust_n: 0.006", "thrust_n: 0.006\n    thrust_n: 600.0"))
    (tmp / "escape.yaml").write_text(DEFAULT.replace("name: ep_gemini", "name: ../../x"))
    (tmp / "keydir.yaml").write_text(DEFAULT.replace("    key_id: ground-key-1",
                                                     f"    key_id: ground-key-1\n    key_file: {tmp}"))
    (tmp / "outage.yaml").write_text(DEFAULT.replace(
        "outages: []", "outages: [{start_days: \"a\", end_days: 2.0, spacecraft: both}]"))
    (tmp / "station.yaml").write_text(DEFAULT.replace("lat_deg: 22.99", "lat_deg: \"north\""))
    (tmp / "ecc.yaml").write_text(DEFAULT.replace("e: 0.0019", "e: 0.5"))
    (tmp / "epoch.yaml").write_text(DEFAULT.replace("2024-06-01T00:00:00Z", "1900-06-01T00:00:00Z"))
    (tmp / "keyid.yaml").write_text(DEFAULT.replace("key_id: ground-key-1", "key_id: " + "x" * 36))
    (tmp / "commissioning.yaml").write_text(DEFAULT.replace("commissioning_days: 30.0",
                                                            "commissioning_days: 1.0e+300"))
    (tmp / "latin1.csv").write_bytes(b"t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps\n0,\xff\xfe,0,0,0,0,0\n")
    (tmp / "deep.csv").write_text(DEEP)
    (tmp / "case_latin1.yaml").write_bytes(pathlib.Path(J2).read_bytes().replace(b"J2-only", b"J2-\xe9only"))
    (tmp / "case_deep.yaml").write_text(DEEP)
    (tmp / "case_1s.yaml").write_text(pathlib.Path(J2).read_text().replace("step_s: 60.0", "step_s: 1.0"))


CASES = [
    # (argv, extra environment, text the one line must contain)
    (["run", "../scenarios/ep_gemini"], {}, "../scenarios/ep_gemini: no such scenario file"),
    (["run", ".."], {}, "..: not a scenario name"),
    (["run", "escape.yaml"], {}, "escape.yaml: scenario.name: must be a name"),
    (["run", "/dev/zero"], {}, "/dev/zero: not a regular file"),
    (["run", "latin1.yaml"], {}, "latin1.yaml: not UTF-8 text"),
    (["run", "deep.yaml"], {}, "deep.yaml: nested deeper than 20 levels"),
    (["run", "huge.yaml"], {}, "huge.yaml: larger than 1024 KiB"),
    (["run", "dup.yaml"], {}, "dup.yaml: chaser.thruster.thrust_n: duplicate key"),
    (["run", "keydir.yaml"], {}, "keydir.yaml: ground.uplink.key_file: is a directory"),
    (["run", "outage.yaml"], {}, "outage.yaml: gnss.outages[0].start_days: must be a number"),
    (["run", "station.yaml"], {}, "station.yaml: ground.contacts.stations[0].lat_deg: must be a number"),
    (["run", "ecc.yaml"], {}, "ecc.yaml: target.initial_elements.e: must be < 0.1"),
    (["run", "epoch.yaml"], {}, "epoch.yaml: scenario.epoch_utc: must be inside the time-scale tables"),
    (["run", "keyid.yaml"], {}, "keyid.yaml: ground.uplink.key_id: must be 1..16 printable ASCII"),
    (["run", "commissioning.yaml"], {}, "commissioning.yaml: flight.commissioning_days: must be <= 1096"),
    (["run", "--port", "70000"], {}, "argument --port: must be a TCP port 0..65535"),
    (["sim", "--port", "-1"], {}, "argument --port: must be a TCP port 1..65535"),
    (["flight", "--port", "abc"], {}, "argument --port: must be a TCP port number"),
    (["ground", "--port", "0"], {}, "argument --port: must be a TCP port 1..65535"),
    (["record", "--port", "99999"], {}, "argument --port: must be a TCP port 1..65535"),
    (["replay", "log.mcap", "--port", "70000"], {}, "argument --port: must be a TCP port 1..65535"),
    (["run", "short_setup", "--days", "1e-9"], {}, "argument --days: must be 0.001 .. 1096 days, got 1e-09"),
    (["run", "--days", "nan"], {}, "argument --days: must be a finite number"),
    (["run", "--days", "1e9"], {}, "argument --days: must be 0.001 .. 1096 days"),
    (["run", "--seed", "-1"], {}, "argument --seed: must be 0 .. 2**64-1"),
    (["run", "--seed", "x"], {}, "argument --seed: must be an integer"),
    (["run", "short_setup", "--in-process"], {"EPG_UPLINK_KEY": "zz"}, "$EPG_UPLINK_KEY is not valid hex"),
    (["run", "short_setup"], {"EPG_UPLINK_KEY": "abcd"}, "$EPG_UPLINK_KEY is shorter than 16 bytes"),
    (["flight", "short_setup", "--port", "1"], {"EPG_UPLINK_KEY": "not hex"}, "$EPG_UPLINK_KEY is not valid hex"),
    (["run", "short_setup"], {"EPG_PROVISIONAL_GRANTS": "yes"}, "$EPG_PROVISIONAL_GRANTS='yes': give 1 (on, the default) or 0"),
    (["sim", "short_setup", "--port", "1"], {"EPG_PROVISIONAL_GRANTS": "2"}, "$EPG_PROVISIONAL_GRANTS='2': give 1"),
    (["run", "short_setup"], {"EPG_ZENOH_BLOCK_BOUND_S": "0"}, "$EPG_ZENOH_BLOCK_BOUND_S='0': give seconds between"),
    (["sim", "short_setup", "--port", "1"], {"EPG_ZENOH_BLOCK_BOUND_S": "x"}, "$EPG_ZENOH_BLOCK_BOUND_S='x': give seconds"),
    (["propagate", J2, "--days", "1e9", "--out", "x.csv"], {}, "--days: must be 0.001 .. 1096 days"),
    (["propagate", "case_1s.yaml", "--days", "200", "--out", "x.csv"], {}, "is 17,280,000 rows, more than 10,000,000"),
    (["propagate", "case_latin1.yaml", "--days", "1", "--out", "x.csv"], {}, "case_latin1.yaml: not UTF-8 text"),
    (["propagate", "case_deep.yaml", "--days", "1", "--out", "x.csv"], {}, "case_deep.yaml: nested deeper than"),
    (["osc2mean", "latin1.csv", "out.csv"], {}, "latin1.csv: not UTF-8 text"),
    (["osc2mean", "deep.csv", "out.csv"], {}, "deep.csv: missing column(s)"),
]


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Every case run once, a few at a time (each is a fresh interpreter: ~0.5 s of CPU)."""
    from concurrent.futures import ThreadPoolExecutor

    tmp = tmp_path_factory.mktemp("bad_input")
    _files(tmp)

    def one(case):
        argv, env, _ = case
        return subprocess.run([sys.executable, "-m", "tools.cli", *argv], capture_output=True, text=True, cwd=tmp,
                              timeout=120, env={**os.environ, **env})
    with ThreadPoolExecutor(max_workers=3) as pool:
        return dict(zip(range(len(CASES)), pool.map(one, CASES)))


@pytest.mark.parametrize("k", range(len(CASES)), ids=[" ".join(c[0])[:60] for c in CASES])
def test_bad_input_is_one_line_and_exit_2(results, k):
    argv, _, expect = CASES[k]
    p = results[k]
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr
    assert len(lines) == 1, p.stderr
    assert expect in lines[0], lines[0]
    assert lines[0].startswith(f"epg {argv[0]}: error: ")


def test_an_empty_key_variable_counts_as_unset(monkeypatch, tmp_path):
    key_file = tmp_path / "k.key"
    key_file.write_text("ab" * 32 + "\n")
    key_file.chmod(0o600)
    monkeypatch.setenv("EPG_UPLINK_KEY", "")
    assert keys.load_uplink_key("EPG_UPLINK_KEY", key_file) == bytes.fromhex("ab" * 32)


def test_the_run_folder_stays_under_the_output_root(tmp_path):
    from tools.cli.commands.run import default_out
    from tools.errors import InputError

    root = tmp_path / "runs"
    assert default_out("short_setup", root).parent == root
    for name in ("../../x", "..", "a/b", ""):
        with pytest.raises(InputError, match="outside"):
            default_out(name, root)
