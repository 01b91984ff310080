"""The codec's contract beyond the round trip: one exception for bad input, validation, log format 2."""
import json
import math

import numpy as np
import pytest

from interfaces import codec
from interfaces.messages import ClockGrantMsg, EventMsg, GnssFixMsg

FIX = GnssFixMsg(1717200000000000000, "chaser", (7.0e6, -1.5e-5, 2.5e16), (1.0, 2.0, 3.0), 5.0, 0.05)
TOPIC = "epg/sim/gnss/chaser"


def _payload(**changes) -> bytes:
    d = json.loads(codec.encode(FIX, 4, FIX.t_ns))
    d.update(changes)
    return json.dumps(d).encode()


@pytest.mark.parametrize("payload", [
    b"", b"not json", b"[1, 2]", b'{"seq": 0}',
    _payload(t_ns=1.5),                        # float for an int
    _payload(r_gcrf_m=[1.0, 2.0]),             # Vec3 of two
    _payload(spacecraft=3),                    # int for a str
    _payload(extra_field=1),                   # not in the schema (additionalProperties: false)
    _payload(seq="4"),                         # envelope of the wrong type
], ids=["empty", "text", "array", "envelope-only", "float-int", "short-vec", "int-str", "unknown", "seq-str"])
def test_every_undecodable_payload_raises_the_one_decode_error(payload):
    with pytest.raises(codec.DecodeError, match=TOPIC):
        codec.decode(TOPIC, payload)


def test_an_unknown_topic_is_a_decode_error_and_still_a_key_error():
    with pytest.raises(codec.DecodeError) as info:
        codec.decode("epg/nothing/here", b"{}")
    assert isinstance(info.value, KeyError) and isinstance(info.value, ValueError)
    assert str(info.value).startswith("bad payload on 'epg/nothing/here'")


def test_floats_decode_to_the_same_bits_whatever_their_decimal_form():
    """Format 1 (Python repr: 1.5e-05, 2.5e+16) and format 2 (1.5e-5, 2.5e16) are one value."""
    new = codec.encode(FIX, 4, FIX.t_ns)
    old = json.dumps(json.loads(new), separators=(",", ":")).encode()  # Python json, as format 1 wrote it
    assert b"e-05" in old and b"e-05" not in new
    assert codec.decode(TOPIC, old)[0] == codec.decode(TOPIC, new)[0] == FIX
    assert codec.decode(TOPIC, new)[0].r_gcrf_m[1] == -1.5e-5


def test_envelope_comes_first_in_a_fixed_form_and_text_stays_utf8_json():
    ev = EventMsg(1, "sim", "info", "x", "Δv 0.2 m/s, null")
    payload = codec.encode(ev, 12, 7)
    assert payload.startswith(b'{"seq":12,"pub_ns":7,"t_ns":1,')
    assert json.loads(payload)["text"] == "Δv 0.2 m/s, null"   # a 'null' inside text is no NaN
    assert codec.decode("epg/sim/event", payload)[0] == ev


def test_numpy_scalars_encode_as_plain_numbers_and_nonfinite_values_are_refused():
    msg = GnssFixMsg(1, "chaser", (np.float64(1.25), 0.0, 0.0), (0.0, 0.0, 0.0), np.float64(5.0), 0.05)
    back = codec.decode(TOPIC, codec.encode(msg, 0, 1))[0]
    assert back.r_gcrf_m[0] == 1.25 and type(back.sigma_pos_m) is float
    for bad in (math.inf, -math.inf, math.nan):
        with pytest.raises(ValueError, match="not finite"):
            codec.encode(GnssFixMsg(1, "chaser", (0.0, bad, 0.0), (0.0, 0.0, 0.0), 5.0, 0.05), 0, 1)


def test_a_payload_is_decoded_once_and_its_message_shared_per_topic():
    g = ClockGrantMsg(5, 1, 0, 10, {"epg/sim/clock": 2}, ["flight", "ground"])
    payload = codec.encode(g, 1, 5)
    first = codec.decode("epg/sim/clock", payload)
    again = codec.decode("epg/sim/clock", bytes(bytearray(payload)))  # equal bytes, another object
    assert again[0] is first[0] and again[1:] == (1, 5)
    other = codec.encode(ClockGrantMsg(6, 2, 0, 10, {"epg/sim/clock": 3}, ["flight", "ground"]), 2, 6)
    assert codec.decode("epg/sim/clock", other)[0].t_ns == 6


# ---------------------------------------------------------------------------- frames
def _fixes(n):
    return [codec.encode(GnssFixMsg(FIX.t_ns + k, "chaser", FIX.r_gcrf_m, FIX.v_gcrf_m_s, 5.0, 0.05),
                         k, FIX.t_ns) for k in range(n)]


def test_a_frame_of_one_message_is_its_payload_and_a_frame_splits_back_into_its_payloads():
    ps = _fixes(3) + [codec.encode(EventMsg(FIX.t_ns, "sim", "info", "x", "two\nlines"), 0, FIX.t_ns)]
    assert all(b"\n" not in p for p in ps)           # compact JSON escapes a newline in a string
    assert codec.join_frame(ps[:1]) is ps[0]
    frame = codec.join_frame(ps)
    assert codec.split_frame(frame) == ps and codec.frame_len(frame) == 4 and codec.frame_len(ps[0]) == 1


def test_a_frames_decoding_is_the_decoding_of_each_line_and_a_bad_line_spoils_only_itself():
    ps = _fixes(3)
    one_by_one = [codec.decode(TOPIC, p) for p in ps]
    assert codec.decode_frame(TOPIC, codec.join_frame(ps)) == one_by_one
    for bad in (b"", b"junk", _payload(extra_field=1)):
        got = codec.decode_frame(TOPIC, codec.join_frame([ps[0], bad, ps[1], ps[2]]))
        assert isinstance(got[1], codec.DecodeError)
        assert got[:1] + got[2:] == one_by_one
    with pytest.raises(codec.DecodeError):
        codec.decode_frame("epg/evil/topic", codec.join_frame(ps))


def _spread(ps):
    """A frame whose lines are not one message each, though it has as many messages as lines:
    the first message spread over two lines (JSON allows a newline between tokens), the next two
    on one line."""
    cut = ps[0].index(b",") + 1
    return b"\n".join([ps[0][:cut], ps[0][cut:], ps[1] + b" " + ps[2]] + ps[3:])


def test_a_frame_is_decoded_line_by_line_also_when_its_messages_do_not_keep_to_their_lines():
    ps = _fixes(5)
    frame = _spread(ps)
    lines = codec.split_frame(frame)
    assert len(lines) == 5 and len(codec._lines_decoder(GnssFixMsg)[0](frame)) == 5  # the count matches
    got = codec.decode_frame(TOPIC, frame)
    assert [type(g) for g in got[:3]] == [codec.DecodeError] * 3   # as each line alone: none decodes
    assert got[3:] == [codec.decode(TOPIC, p) for p in ps[3:]]
    assert codec.frame_envelopes(TOPIC, frame) is None


def test_a_frame_s_envelopes_are_those_of_its_lines_when_every_line_decodes():
    ps = _fixes(4)
    assert codec.frame_envelopes(TOPIC, codec.join_frame(ps)) == [
        (seq, pub, msg.t_ns) for msg, seq, pub in (codec.decode(TOPIC, p) for p in ps)]
    for bad in (b"", b"junk", _payload(extra_field=1), ps[0][:-1]):
        assert codec.frame_envelopes(TOPIC, codec.join_frame([ps[0], bad, ps[1]])) is None
    with pytest.raises(codec.DecodeError):
        codec.frame_envelopes("epg/evil/topic", codec.join_frame(ps))
    with pytest.raises(codec.FrameError):
        codec.frame_envelopes(TOPIC, codec.join_frame([ps[0], b" " * codec.MAX_FRAME_BYTES]))


def test_publishers_cut_frames_within_the_bounds_receivers_refuse_beyond(monkeypatch):
    ps = _fixes(10)
    assert list(codec.frames(ps)) == [codec.join_frame(ps)]
    monkeypatch.setattr(codec, "MAX_FRAME_MESSAGES", 4)
    assert [codec.frame_len(f) for f in codec.frames(ps)] == [4, 4, 2]
    with pytest.raises(codec.FrameError, match="lines"):
        codec.split_frame(codec.join_frame(ps))
    monkeypatch.setattr(codec, "MAX_FRAME_MESSAGES", 10_000)
    monkeypatch.setattr(codec, "MAX_FRAME_BYTES", 3 * len(ps[0]) + 2)
    cut = list(codec.frames(ps))
    assert b"\n".join(cut) == codec.join_frame(ps) and all(len(f) <= codec.MAX_FRAME_BYTES for f in cut)
    with pytest.raises(codec.FrameError, match="bytes"):
        codec.decode_frame(TOPIC, codec.join_frame(ps))
