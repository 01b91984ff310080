"""JSON encoding of messages (what goes on zenoh and into MCAP, byte for byte).

Encoded form (log format 2): one compact UTF-8 JSON object with the envelope fields
``seq`` (publisher's per-topic counter) and ``pub_ns`` (simulated time of sending)
followed by the message fields in declaration order. Floats are written as their
shortest round-trip decimal (msgspec: ``1.5e-5``; Python's ``json`` wrote ``1.5e-05``,
log format 1: the same values, so either form decodes to the same bits). NaN and
infinities are refused (not JSON, and never a valid value).

Decoding parses straight into the message's frozen dataclass through msgspec and
validates it against the declared field types: a wrong type, a missing or unknown field,
a tuple of the wrong length, malformed JSON or an unknown topic all raise
:class:`DecodeError`, the one exception of this module for undecodable input.

Each process decodes a payload once: the last payload of every topic is remembered, so
the several subscribers of one message in a process (the in-process run's flight and
ground nodes both take every grant) share one decoded message. Decoded messages are
therefore shared and must be treated as read-only (the dataclasses are frozen; their
``dict`` fields are not copied).

Why msgspec (measured on the default scenario's messages): encoding ~5x and decoding
~4x faster than ``json`` with the dataclass built by hand, with type validation for free.
"""
from __future__ import annotations

import dataclasses
import math
import typing
from functools import lru_cache

import msgspec

from interfaces import registry

#: Version of the payload encoding, stored in every log's manifest (``payload_format``).
#: 1: Python ``json`` (floats as ``repr``, ASCII only); 2: msgspec (shortest floats, UTF-8).
FORMAT_VERSION = 2

__all__ = ["DecodeError", "FORMAT_VERSION", "decode", "encode"]


class DecodeError(ValueError, KeyError):
    """A payload that is not a valid encoded message of its topic's type.

    Raised by :func:`decode` for malformed JSON, a field missing, unknown or of the wrong
    type (or a tuple of the wrong length), and for a topic no message type is registered
    for. A ``ValueError`` (and, for the unknown topic's sake, a ``KeyError``): callers
    written against the earlier codec keep working.
    """

    __str__ = Exception.__str__  # not KeyError's quoted repr


def _enc_hook(obj):
    """numpy scalars (float64 subclasses float in ``json``'s eyes, not msgspec's)."""
    if hasattr(obj, "dtype") and getattr(obj, "shape", None) == ():
        return obj.item()
    raise TypeError(f"cannot encode a {type(obj).__name__} in a message")


_encode_body = msgspec.json.Encoder(enc_hook=_enc_hook).encode


def _finite(value) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, (tuple, list)):
        return all(_finite(v) for v in value)
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    return True


def encode(msg, seq: int, pub_ns: int) -> bytes:
    """Message -> JSON bytes (raises ValueError on NaN/inf)."""
    body = _encode_body(msg)
    if b"null" in body:  # msgspec writes NaN and infinities as null; no field is ever None
        for f in dataclasses.fields(msg):
            if not _finite(getattr(msg, f.name)):
                raise ValueError(f"{type(msg).__name__}.{f.name} is not finite: not encodable")
    return b'{"seq":%d,"pub_ns":%d,%s' % (seq, pub_ns, body[1:])


@lru_cache(maxsize=None)
def _decoder(cls: type) -> tuple:
    """msgspec decoder of ``cls``'s encoded form (envelope + fields, nothing else)."""
    hints = typing.get_type_hints(cls)
    fields = [("seq", int), ("pub_ns", int)] + [(f.name, hints[f.name]) for f in dataclasses.fields(cls)]
    wire = msgspec.defstruct(f"{cls.__name__}Wire", fields, forbid_unknown_fields=True)
    return msgspec.json.Decoder(wire).decode, msgspec.structs.astuple


_last: dict[str, tuple[bytes, tuple]] = {}


def _refuse_constant(name: str):
    raise TypeError(f"non-finite number {name}")


def decode(topic: str, payload: bytes):
    """JSON bytes on ``topic`` -> (message, seq, pub_ns). Raises :class:`DecodeError` on a bad payload."""
    hit = _last.get(topic)
    if hit is not None and hit[0] == payload:
        return hit[1]
    try:
        cls = registry.type_for_topic(topic)
    except (KeyError, TypeError) as exc:
        raise DecodeError(f"bad payload on {topic!r}: no message type is registered for this topic") from exc
    dec, astuple = _decoder(cls)
    try:
        values = astuple(dec(payload))
        msg = cls(*values[2:])
    except (msgspec.DecodeError, TypeError, ValueError) as exc:
        raise DecodeError(f"bad payload on {topic}: {exc}") from exc
    out = (msg, values[0], values[1])
    if type(payload) is bytes:
        _last[topic] = (payload, out)
    return out
