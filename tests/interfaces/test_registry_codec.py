"""The message contract: one registry, derived topics and schemas, lossless JSON codec."""
import dataclasses
import json
import math

import pytest

from interfaces import codec, registry
from interfaces.messages import GnssFixMsg, ThrustCommandMsg, TimeRequestMsg


def _example(cls):
    vals = {}
    for f in dataclasses.fields(cls):
        tp = cls.__annotations__[f.name]
        if f.name == "t_ns":
            vals[f.name] = 1717200000000000000
        elif f.name in ("spacecraft",):
            vals[f.name] = "chaser"
        elif f.name in ("participant",):
            vals[f.name] = "flight"
        elif f.name in ("source",):
            vals[f.name] = "flight"
        elif "int" in str(tp):
            vals[f.name] = 7
        elif "float" in str(tp):
            vals[f.name] = 0.1 + 0.2
        elif "bool" in str(tp):
            vals[f.name] = True
        elif "Vec3" in str(tp):
            vals[f.name] = (1.0, -2.5e-300, 3e300)
        elif str(tp).startswith("list"):
            vals[f.name] = ["flight", "ground"]
        elif tp in ("tuple", tuple):
            vals[f.name] = (1.0, 2.0)
        elif tp in ("dict", dict):
            vals[f.name] = {"epg/sim/clock": 3}
        else:
            vals[f.name] = "x"
    return cls(**vals)


@pytest.mark.parametrize("cls", list(registry.all_types().values()), ids=lambda c: c.__name__)
def test_every_message_round_trips_bit_exactly_and_matches_its_schema(cls):
    msg = _example(cls)
    topic = registry.topic_of(msg)
    assert registry.type_for_topic(topic) is cls
    payload = codec.encode(msg, seq=3, pub_ns=msg.t_ns)
    back, seq, pub = codec.decode(topic, payload)
    assert back == msg and seq == 3 and pub == msg.t_ns
    schema = json.loads(registry.schema_json(cls))
    doc = json.loads(payload)
    assert set(doc) == set(schema["properties"]) == set(schema["required"])
    for name, prop in schema["properties"].items():
        py = {"integer": int, "number": (int, float), "boolean": bool, "string": str, "array": list, "object": dict}
        assert isinstance(doc[name], py[prop["type"]]), name
        assert prop["description"], f"{cls.__name__}.{name} has no description"


def test_topics_are_unique_and_under_epg():
    topics = registry.all_topics()
    assert len(topics) == len(set(topics))
    assert all(t.startswith("epg/") for t in topics)
    assert "epg/sim/gnss/target" in topics and "epg/flight/thrust" in topics and "epg/sim/clock" in topics


def test_field_names_carry_units_or_are_dimensionless():
    units = ("_ns", "_m", "_m_s", "_rad", "_kg", "_n", "_s", "_unit", "_w", "_j", "_hex", "_sha256")
    dimensionless = {"spacecraft", "participant", "step", "sent", "sent_total", "published", "status", "reason",
                     "kind", "burn_id", "axis", "sign", "block", "station", "theory", "ex", "ey", "sigma",
                     "n_fixes", "frame_seq", "accepted", "phase", "soc", "delta_e", "delta_ex", "delta_ey",
                     "have_uplink", "from_phase", "to_phase", "n_burns", "detail", "source", "severity",
                     "event_id", "text", "sunlit_fraction", "steps", "firing_inhibited", "thruster_suspect",
                     "participants"}
    for cls in registry.all_types().values():
        for f in dataclasses.fields(cls):
            counter = f.name.startswith("n_")  # counts are dimensionless by construction
            assert f.name in dimensionless or counter or f.name.endswith(units), \
                f"{cls.__name__}.{f.name}: no unit in the name"


def test_nan_is_refused_loudly():
    msg = GnssFixMsg(1, "chaser", (math.nan, 0.0, 0.0), (0.0, 0.0, 0.0), 5.0, 0.05)
    with pytest.raises(ValueError):
        codec.encode(msg, 0, 1)


def test_messages_are_frozen():
    msg = ThrustCommandMsg(1, 1, 2, 3, "S", 1, 0.006, "u_cor")
    with pytest.raises(dataclasses.FrozenInstanceError):
        msg.thrust_n = 1.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        ThrustCommandMsg(1, 1, 2, 3, "S", 1, 0.006, "u_cor", thrust_mn=6)  # typo is not an attribute


def test_bad_payload_is_a_clear_error():
    with pytest.raises(ValueError, match="epg/time/request/flight"):
        codec.decode("epg/time/request/flight", b'{"seq":0,"pub_ns":0,"t_ns":1}')
    with pytest.raises(KeyError):
        registry.type_for_topic("epg/nothing/here")
    assert registry.type_for_topic("epg/time/request/ground") is TimeRequestMsg


@pytest.mark.parametrize("cls", list(registry.all_types().values()), ids=lambda c: c.__name__)
def test_a_decoded_message_is_the_one_its_class_builds_from_the_decoded_values(cls):
    """The codec sets a frozen message's slots itself (no ``__init__`` call per message): the
    result is what ``cls(*values)`` gives, field for field and type for type, and still frozen."""
    import msgspec

    msg = _example(cls)
    topic = registry.topic_of(msg)
    payload = codec.encode(msg, seq=3, pub_ns=msg.t_ns)
    wire = codec._decoder(cls)[0](payload)
    ref = cls(*msgspec.structs.astuple(wire)[2:])
    for back in (codec.decode(topic, payload)[0], codec.decode_frame(topic, payload + b"\n" + payload)[1][0]):
        assert type(back) is cls and back == ref == msg
        for f in dataclasses.fields(cls):
            a, b = getattr(back, f.name), getattr(ref, f.name)
            assert type(a) is type(b) and a == b, f.name
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(back, "t_ns", 0)
