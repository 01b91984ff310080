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
    g = ClockGrantMsg(5, 1, 0, 10, {"epg/sim/clock": 2})
    payload = codec.encode(g, 1, 5)
    first = codec.decode("epg/sim/clock", payload)
    again = codec.decode("epg/sim/clock", bytes(bytearray(payload)))  # equal bytes, another object
    assert again[0] is first[0] and again[1:] == (1, 5)
    other = codec.encode(ClockGrantMsg(6, 2, 0, 10, {"epg/sim/clock": 3}), 2, 6)
    assert codec.decode("epg/sim/clock", other)[0].t_ns == 6
