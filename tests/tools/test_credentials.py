"""tools.runtime.credentials: per-run bus users (0600) and the access-control list built from the registry."""
import os
import stat
import subprocess
import sys

import pytest

from interfaces.bus import key_matches
from interfaces.registry import all_topics
from tools.runtime import credentials


def test_create_writes_a_private_users_file_with_one_random_password_per_role(tmp_path):
    c = credentials.create(tmp_path / "c")
    assert stat.S_IMODE(os.stat(c.users_file).st_mode) == 0o600
    assert stat.S_IMODE(os.stat(c.directory).st_mode) == 0o700
    assert set(c.passwords) == set(credentials.ROLES)
    pws = list(c.passwords.values())
    assert len(set(pws)) == len(pws) and all(len(bytes.fromhex(p)) == 32 for p in pws)
    assert credentials.load(c.directory) == c
    with pytest.raises(credentials.CredentialsError, match="already exists"):
        credentials.create(c.directory)


def test_unsafe_missing_or_malformed_files_are_refused_in_one_line(tmp_path):
    c = credentials.create(tmp_path / "c")
    os.chmod(c.users_file, 0o640)
    with pytest.raises(credentials.CredentialsError, match="readable by group or others"):
        credentials.load(c.directory)
    with pytest.raises(credentials.CredentialsError, match="no such file"):
        credentials.load(tmp_path / "nothing")
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / credentials.USERS_FILE).write_text("mallory:secret\n")
    os.chmod(bad / credentials.USERS_FILE, 0o600)
    with pytest.raises(credentials.CredentialsError, match="not a bus users file"):
        credentials.load(bad)


def test_cli_names_a_bad_credentials_directory_with_exit_2(tmp_path):
    r = subprocess.run([sys.executable, "-m", "tools.cli", "flight", "short_setup", "--port", "1",
                        "--credentials", str(tmp_path / "none")], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "--credentials" in r.stderr and "no such file" in r.stderr


def _allowed(acl, role, message, flow, topic):
    ids = {i for p in acl["policies"] if role in p["subjects"] for i in p["rules"]}
    hits = [r for r in acl["rules"] if r["id"] in ids and message in r["messages"] and flow in r["flows"]
            and any(key_matches(k, topic) for k in r["key_exprs"])]
    return bool(hits) and not any(r["permission"] == "deny" for r in hits)


def _owner(topic):
    parts = topic.split("/")
    return parts[3] if parts[1] == "time" else parts[1]


def test_exactly_the_owner_may_put_on_each_topic_and_the_recorder_puts_nothing():
    acl = credentials.access_control()
    assert acl["default_permission"] == "deny"
    for topic in all_topics():
        putters = {r for r in credentials.ROLES if _allowed(acl, r, "put", "ingress", topic)}
        assert putters == {_owner(topic)}, topic
        assert _allowed(acl, "recorder", "declare_subscriber", "ingress", topic)
        assert _allowed(acl, "recorder", "put", "egress", topic)
    assert not _allowed(acl, "flight", "put", "egress", "epg/sim/truth/chaser")  # not an input of flight
    assert _allowed(acl, "flight", "put", "egress", "epg/ground/uplink")


def test_an_observer_is_sent_no_bundle_of_the_runs_components_but_the_progress_feed_and_plain_topics():
    from interfaces import bundle

    acl = credentials.access_control()
    for src in ("sim", "flight", "ground"):
        for dst in credentials.COMPONENTS:
            assert not _allowed(acl, "observer", "put", "egress", bundle.key(src, dst)), (src, dst)
        assert _allowed(acl, "recorder", "put", "egress", bundle.key(src, "recorder"))
    assert _allowed(acl, "observer", "put", "egress", bundle.key("sim", "watch"))
    assert _allowed(acl, "observer", "declare_subscriber", "ingress", "epg/**")   # (a replay's observers)
    for topic in all_topics():
        assert _allowed(acl, "observer", "put", "egress", topic), topic


def test_each_component_declares_only_its_own_liveliness_token():
    acl = credentials.access_control()
    for role in credentials.ROLES:
        for comp in credentials.COMPONENTS:
            ok = _allowed(acl, role, "liveliness_token", "ingress", f"epg/alive/{comp}")
            assert ok == (role == comp), (role, comp)
    assert _allowed(acl, "observer", "liveliness_token", "ingress", "epg/alive/pytest-sub")


def test_only_a_participant_may_ask_the_recorder_for_its_own_history():
    acl = credentials.access_control()
    for role in credentials.ROLES:
        for whose in ("flight", "ground"):
            key = credentials.HISTORY.format(role=whose)
            assert _allowed(acl, role, "query", "ingress", key) == (role == whose), (role, whose)
    assert _allowed(acl, "recorder", "declare_queryable", "ingress", credentials.HISTORY.format(role="flight"))
    assert not _allowed(acl, "observer", "declare_queryable", "ingress", credentials.HISTORY.format(role="flight"))


def test_history_framing_round_trips_any_bytes():
    from tools.runtime.processes import pack_history, unpack_history

    items = [("epg/sim/clock", b'{"seq":0}'), ("epg/ground/uplink", bytes(range(256))), ("epg/x", b"")]
    assert unpack_history(pack_history(items)) == items
