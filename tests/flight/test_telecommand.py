"""Tests of flight.telecommand.UplinkVerifier: acceptance and every rejection path.

Frames are built with ground.uplink.UplinkBuilder (the same layout module,
interfaces.uplink_frame) or forged by hand where the builder would refuse; the MAC is
checked independently with hashlib/hmac.
"""
import hashlib
import hmac
import json
import struct

import pytest

from flight.telecommand import REASONS, UplinkVerifier
from ground.uplink import UplinkBuilder, build_payload
from interfaces.keys import key_fingerprint
from interfaces.uplink_frame import HEADER_LEN, MAC_LEN, compute_mac, encode_payload, pack_frame

KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))
KEY_ID = "ground-key-1"
S = 1_000_000_000
NOW = 1_800_000_000 * S


def _est(a=6922.5e3):
    sig = {"a_m": 1.3, "ex": 7e-7, "ey": 7e-7, "i_rad": 4e-7, "raan_rad": 7e-7, "u_rad": 2e-6}
    return {"epoch_t_s": 1000.0, "a_m": a, "ex": 8e-4, "ey": 3e-4, "i_rad": 0.611, "raan_rad": 1.0,
            "u_rad": 0.3, "sigma": sig}


def _payload(**over):
    p = build_payload(_est(), _est(6920e3))
    p.update(over)
    return p


def _verifier(**kw):
    kw.setdefault("key_id", KEY_ID)
    return UplinkVerifier(KEY, window=8, max_age_ns=3600 * S, **kw)


def _frame(seq=1, t_ns=NOW, payload=None, key=KEY, key_id=KEY_ID):
    raw = payload if isinstance(payload, bytes) else encode_payload(payload or _payload())
    return pack_frame(key, key_id, seq, t_ns, raw)


def test_accept_and_payload_round_trip():
    v = _verifier()
    b = UplinkBuilder(KEY, KEY_ID)
    seq, frame = b.build(NOW, _est(), _est(6920e3))
    assert seq == 1 and b.next_seq == 2
    ok, reason, payload = v.verify(frame, NOW + 600 * S)
    assert ok and reason == "accepted"
    assert payload["target"]["a_m"] == 6922.5e3 and payload["chaser"]["a_m"] == 6920e3
    assert v.counters["accepted"] == 1 and v.rejected == 0 and v.last_seq == 1
    ev = v.drain_events()
    assert len(ev) == 1 and ev[0].event_id == "tc_accepted" and ev[0].severity == "info"
    # independent MAC check and sorted-key JSON
    body, mac = frame[:-MAC_LEN], frame[-MAC_LEN:]
    assert mac == hmac.new(KEY, body, hashlib.sha256).digest()
    text = frame[HEADER_LEN:-MAC_LEN].decode()
    assert text == json.dumps(json.loads(text), sort_keys=True, separators=(",", ":"))


def _expect(v, frame, reason, now=NOW):
    v.drain_events()
    before = dict(v.counters)
    ok, got, payload = v.verify(frame, now)
    assert (ok, got, payload) == (False, reason, None)
    assert v.counters[reason] == before[reason] + 1
    ev = v.drain_events()
    assert len(ev) == 1 and ev[0].event_id == f"tc_rejected_{reason}" and ev[0].severity == "warning"
    assert KEY.hex() not in ev[0].text


def test_bad_mac_wrong_key_and_tampering():
    v = _verifier()
    _expect(v, _frame(key=OTHER_KEY), "bad_mac")
    f = bytearray(_frame())
    f[HEADER_LEN + 5] ^= 0x01            # flip one payload bit
    _expect(v, bytes(f), "bad_mac")
    f = bytearray(_frame())
    f[-1] ^= 0x80                         # flip one MAC bit
    _expect(v, bytes(f), "bad_mac")
    f = bytearray(_frame(seq=1))
    struct.pack_into(">Q", f, 22, 2)      # change the sequence number in the header
    _expect(v, bytes(f), "bad_mac")
    assert v.last_seq == 0


def test_replay_and_out_of_window():
    v = _verifier()
    f1 = _frame(seq=1)
    assert v.verify(f1, NOW)[0]
    _expect(v, f1, "replay")                       # the same frame again
    assert v.verify(_frame(seq=3), NOW)[0]          # gaps inside the window are fine
    _expect(v, _frame(seq=2), "replay")             # older than the last accepted
    _expect(v, _frame(seq=3 + 9), "out_of_window")  # window 8
    assert v.verify(_frame(seq=3 + 8), NOW)[0]
    assert v.last_seq == 11


def test_stale_and_future():
    v = _verifier()
    _expect(v, _frame(t_ns=NOW - 3601 * S), "stale")
    _expect(v, _frame(t_ns=NOW + 3601 * S), "future")
    assert v.verify(_frame(t_ns=NOW - 3599 * S), NOW)[0]


@pytest.mark.parametrize("mutate,reason", [
    (lambda f: f[:10], "too_short"),
    (lambda f: b"", "too_short"),
    (lambda f: b"XXXX" + f[4:], "bad_magic"),
    (lambda f: f[:4] + bytes([2]) + f[5:], "bad_version"),
    (lambda f: f + b"\0", "bad_length"),
    (lambda f: f[:-1], "bad_length"),
])
def test_malformed_structure(mutate, reason):
    _expect(_verifier(), mutate(_frame()), reason)


def test_not_bytes():
    _expect(_verifier(), "not a frame", "malformed")


def test_authentic_but_bad_payloads():
    """Frames with a valid MAC whose payload is wrong (a ground bug, not an attack)."""
    v = _verifier()
    _expect(v, _frame(payload=b"{not json"), "bad_json")
    _expect(v, _frame(payload=b"\xff\xfe"), "bad_json")
    _expect(v, _frame(payload=b"[1, 2]"), "bad_json")
    p = _payload()
    del p["chaser"]
    _expect(v, _frame(payload=p), "missing_field")
    p = _payload()
    del p["target"]["u_rad"]
    _expect(v, _frame(payload=p), "missing_field")
    p = _payload()
    del p["target"]["sigma"]["a_m"]
    _expect(v, _frame(payload=p), "missing_field")
    p = _payload()
    p["target"]["a_m"] = "6922500"
    _expect(v, _frame(payload=p), "bad_field")
    _expect(v, _frame(payload=_payload(schema=99)), "bad_field")
    raw = encode_payload(_payload()).replace(b'"a_m":6922500.0', b'"a_m":NaN', 1)
    assert b"NaN" in raw
    _expect(v, _frame(payload=raw), "non_finite")
    raw = encode_payload(_payload()).replace(b'"a_m":6922500.0', b'"a_m":1e999', 1)
    _expect(v, _frame(payload=raw), "non_finite")
    assert v.last_seq == 0 and v.counters["accepted"] == 0
    assert v.verify(_frame(seq=1), NOW)[0]          # the sequence was not consumed


def test_no_key_and_unknown_key_id():
    _expect(UplinkVerifier(None, window=8, max_age_ns=S), _frame(), "no_key")
    _expect(_verifier(), _frame(key_id="other-key"), "unknown_key")


def test_counters_cover_all_reasons_and_key_never_shown():
    v = _verifier()
    assert set(REASONS) <= set(v.counters)
    assert KEY.hex() not in repr(v) and key_fingerprint(KEY) in repr(v)
    b = UplinkBuilder(KEY, KEY_ID)
    assert KEY.hex() not in repr(b) and str(list(KEY)) not in repr(b)


def test_replay_verifies_with_key_from_environment(monkeypatch, tmp_path):
    b = UplinkBuilder(KEY, KEY_ID)
    frames = [b.build_raw(NOW + k * S, encode_payload(_payload()))[1] for k in range(3)]
    frames.append(frames[1])                                  # a replay in the recording
    live = _verifier()
    answers = [live.verify(f, NOW + 10 * S)[:2] for f in frames]
    manifest = {"uplink_key_id": KEY_ID, "uplink_key_fingerprint": key_fingerprint(KEY)}
    assert KEY.hex() not in json.dumps(manifest)
    monkeypatch.setenv("EPG_UPLINK_KEY", KEY.hex())
    rv = UplinkVerifier.for_replay(manifest["uplink_key_fingerprint"], window=8, max_age_ns=3600 * S,
                                   key_id=KEY_ID, key_file=tmp_path / "absent.key")
    assert [rv.verify(f, NOW + 10 * S)[:2] for f in frames] == answers
    assert answers[-1] == (False, "replay")
    monkeypatch.setenv("EPG_UPLINK_KEY", OTHER_KEY.hex())
    with pytest.raises(ValueError, match="fingerprint"):
        UplinkVerifier.for_replay(manifest["uplink_key_fingerprint"], 8, 3600 * S)


def test_compute_mac_is_hmac_sha256_of_rfc_4231():
    # RFC 4231 test case 2 (key "Jefe"): a published HMAC-SHA256 vector, not our own output
    mac = compute_mac(b"Jefe", b"what do ya want for nothing?")
    assert mac.hex() == "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843"
