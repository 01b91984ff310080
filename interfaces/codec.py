"""JSON encoding of messages (what goes on zenoh and into MCAP, byte for byte).

Encoded form: one compact JSON object with the envelope fields ``seq`` (publisher's
per-topic counter) and ``pub_ns`` (simulated time of sending) followed by the message
fields in declaration order. Floats use Python's shortest round-trip repr, so decoding
gives the same bits; NaN and infinities are refused (not JSON, and never a valid value).
"""
from __future__ import annotations

import dataclasses
import json
import typing
from functools import lru_cache

from interfaces import registry

_dumps = json.JSONEncoder(separators=(",", ":"), allow_nan=False, ensure_ascii=True).encode


@lru_cache(maxsize=None)
def _field_names(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls))


@lru_cache(maxsize=None)
def _tuple_fields(cls: type) -> tuple[str, ...]:
    hints = typing.get_type_hints(cls)
    return tuple(n for n in _field_names(cls) if hints[n] is tuple or typing.get_origin(hints[n]) is tuple)


def encode(msg, seq: int, pub_ns: int) -> bytes:
    """Message -> JSON bytes (raises ValueError on NaN/inf)."""
    d = {"seq": seq, "pub_ns": pub_ns}
    for name in _field_names(type(msg)):
        d[name] = getattr(msg, name)
    return _dumps(d).encode()


def _refuse_constant(name: str):
    raise TypeError(f"non-finite number {name}")


def decode(topic: str, payload: bytes):
    """JSON bytes on ``topic`` -> (message, seq, pub_ns). Raises ValueError on a bad payload."""
    cls = registry.type_for_topic(topic)
    try:
        d = json.loads(payload, parse_constant=_refuse_constant)
        if not isinstance(d, dict):
            raise TypeError(f"a JSON object is expected, got {type(d).__name__}")
        seq = d.pop("seq")
        pub_ns = d.pop("pub_ns")
        for name in _tuple_fields(cls):
            d[name] = tuple(d[name])
        return cls(**d), seq, pub_ns
    except (KeyError, TypeError, RecursionError, json.JSONDecodeError) as exc:
        raise ValueError(f"bad payload on {topic}: {exc}") from exc
