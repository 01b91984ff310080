"""Tests of interfaces.keys: env var first, key file (created 0600), fingerprints."""
import os
import stat

import pytest

from interfaces import keys


def test_env_var_first(monkeypatch, tmp_path):
    monkeypatch.setenv("EPG_TEST_KEY", "00" * 31 + "ff")
    kf = tmp_path / "k"
    kf.write_text("11" * 32)
    os.chmod(kf, 0o600)
    assert keys.load_uplink_key("EPG_TEST_KEY", kf) == bytes(31) + b"\xff"


def test_key_file_and_default_creation(monkeypatch, tmp_path):
    monkeypatch.delenv("EPG_TEST_KEY", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    key = keys.load_uplink_key("EPG_TEST_KEY")
    path = tmp_path / ".config" / "epg" / "uplink.key"
    assert len(key) == 32 and path.exists()
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert keys.load_uplink_key("EPG_TEST_KEY") == key          # stable once created
    assert keys.load_uplink_key("EPG_TEST_KEY", path) == key
    with pytest.raises(FileNotFoundError):
        keys.load_uplink_key("EPG_TEST_KEY", tmp_path / "explicit-missing.key")
    os.chmod(path, 0o644)
    with pytest.raises(PermissionError):
        keys.load_uplink_key("EPG_TEST_KEY", path)


def test_bad_key_errors_do_not_show_the_value(monkeypatch):
    monkeypatch.setenv("EPG_TEST_KEY", "zz-secret-zz")
    with pytest.raises(ValueError) as exc:
        keys.load_uplink_key("EPG_TEST_KEY")
    assert "secret" not in str(exc.value)
    monkeypatch.setenv("EPG_TEST_KEY", "abcd")
    with pytest.raises(ValueError, match="shorter"):
        keys.load_uplink_key("EPG_TEST_KEY")


def test_fingerprint():
    k = bytes(range(32))
    fp = keys.key_fingerprint(k)
    assert len(fp) == 32 and k.hex() not in fp
    assert keys.check_key_fingerprint(k, fp) and not keys.check_key_fingerprint(bytes(32), fp)
    import hashlib, hmac
    assert fp == hmac.new(k, b"epg-key-fingerprint", hashlib.sha256).hexdigest()[:32]


def test_processes_creating_the_default_key_together_all_get_one_key(tmp_path, monkeypatch):
    """epg run starts four processes at once on a fresh machine: no torn or differing keys."""
    import multiprocessing as mp

    import interfaces.keys as keys

    target = tmp_path / "cfg" / "uplink.key"
    monkeypatch.setattr(keys, "DEFAULT_KEY_FILE", target)
    monkeypatch.delenv("EPG_UPLINK_KEY", raising=False)
    ctx = mp.get_context("spawn")  # fork of a threaded process is deprecated
    with ctx.Pool(6) as pool:
        got = pool.map(_load_default, [str(target)] * 24)
    assert len(set(got)) == 1 and len(bytes.fromhex(got[0])) == 32
    assert oct(target.stat().st_mode & 0o777) == "0o600"


def _load_default(path):
    import pathlib

    import interfaces.keys as keys

    keys.DEFAULT_KEY_FILE = pathlib.Path(path)
    return keys.load_uplink_key().hex()
