"""JSON encoding of messages (what goes on zenoh and into MCAP, byte for byte).

Encoded form (log format 2): one compact UTF-8 JSON object with the envelope fields
``seq`` (publisher's per-topic counter) and ``pub_ns`` (simulated time of sending)
followed by the message fields in declaration order. Floats are written as their
shortest round-trip decimal (msgspec: ``1.5e-5``; Python's ``json`` wrote ``1.5e-05``,
log format 1: the same values, so either form decodes to the same bits). NaN and
infinities are refused (not JSON, and never a valid value).

Frames (what one bus publication carries): the payloads one node publishes on one topic
in one step, each exactly as above, joined by ``\n`` (newline-delimited JSON). Compact JSON
never holds a raw newline (msgspec escapes it inside strings), so a frame of one message
is that message's payload: logs, replay and any one-message publisher stay valid. A
frame is refused whole when it is larger than :data:`MAX_FRAME_BYTES` or holds more than
:data:`MAX_FRAME_MESSAGES` lines (:class:`FrameError`); :func:`frames` cuts a publisher's
payloads below both. The log (MCAP) keeps one message per payload, never a frame.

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

#: A frame larger than this is refused whole (far above any step's output: at most ~30 GNSS fixes, ~10 kB).
MAX_FRAME_BYTES = 8 << 20
#: A frame with more lines than this is refused whole.
MAX_FRAME_MESSAGES = 10_000
FRAME_SEP = b"\n"

__all__ = ["DecodeError", "FORMAT_VERSION", "FrameError", "MAX_FRAME_BYTES", "MAX_FRAME_MESSAGES", "decode",
           "decode_frame", "encode", "frame_envelopes", "frame_len", "frames", "join_frame", "split_frame"]


class DecodeError(ValueError, KeyError):
    """A payload that is not a valid encoded message of its topic's type.

    Raised by :func:`decode` for malformed JSON, a field missing, unknown or of the wrong
    type (or a tuple of the wrong length), and for a topic no message type is registered
    for. A ``ValueError`` (and, for the unknown topic's sake, a ``KeyError``): callers
    written against the earlier codec keep working.
    """

    __str__ = Exception.__str__  # not KeyError's quoted repr


class FrameError(ValueError):
    """A frame refused whole: too large, or too many lines (see :data:`MAX_FRAME_BYTES`)."""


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


def _body(msg) -> bytes:
    body = _encode_body(msg)
    if b"null" in body:  # msgspec writes NaN and infinities as null; no field is ever None
        for f in dataclasses.fields(msg):
            if not _finite(getattr(msg, f.name)):
                raise ValueError(f"{type(msg).__name__}.{f.name} is not finite: not encodable")
    return body


def encode(msg, seq: int, pub_ns: int, keep: bool = False) -> bytes:
    """Message -> JSON bytes (raises ValueError on NaN/inf). A message given to :func:`prepare`
    is not encoded again: its prepared body gets the envelope (the same bytes), and is dropped
    unless ``keep`` (an encoding that may not be the one published: give it to :func:`forget`
    once it is)."""
    hit = (_prepared.get if keep else _prepared.pop)(id(msg), None) if _prepared else None
    body = hit[1] if hit is not None and hit[0] is msg else _body(msg)
    return b'{"seq":%d,"pub_ns":%d,%s' % (seq, pub_ns, body[1:])


#: Bodies encoded ahead, by message identity (the message is kept, so its id is not reused).
_prepared: dict[int, tuple[object, bytes]] = {}
#: Bound on the bodies held (a producer that never publishes what it prepared): then cleared.
MAX_PREPARED = 200_000


def prepare(msgs) -> None:
    """Encode the bodies of messages that will be published later, now (the truth's worker
    thread does, in the zenoh simulator process, while the node's thread is on the grant
    chain); :func:`encode` then adds only the envelope. One that does not encode is left to
    :func:`encode` (which raises). Give the ones that will never be published to :func:`forget`."""
    if len(_prepared) > MAX_PREPARED:
        _prepared.clear()
    for m in msgs:
        try:
            _prepared[id(m)] = (m, _body(m))
        except (ValueError, TypeError):
            pass


def forget(msgs) -> None:
    """Drop the prepared bodies of messages that will not be published (a rolled-back segment)."""
    if _prepared:
        for m in msgs:
            _prepared.pop(id(m), None)


@lru_cache(maxsize=None)
def _decoder(cls: type) -> tuple:
    """msgspec decoder of ``cls``'s encoded form (envelope + fields, nothing else), and the
    maker of a ``cls`` from what it decodes (:func:`_maker`)."""
    hints = typing.get_type_hints(cls)
    fields = [("seq", int), ("pub_ns", int)] + [(f.name, hints[f.name]) for f in dataclasses.fields(cls)]
    wire = msgspec.defstruct(f"{cls.__name__}Wire", fields, forbid_unknown_fields=True)
    return msgspec.json.Decoder(wire).decode, _maker(cls)


def _maker(cls: type):
    """``wire -> cls(wire.<field>, ...)``: for a frozen slotted dataclass whose ``__init__`` only
    sets each field in order (no ``__post_init__``, every field an init field), the same object
    built by setting its slots directly, without the generated ``__init__``'s
    ``object.__setattr__`` call per field (1.0 -> 0.6 us a GNSS fix); else through ``cls``."""
    fields = dataclasses.fields(cls)
    names = [f.name for f in fields]
    plain = (all(f.init for f in fields) and not hasattr(cls, "__post_init__")
             and set(names) <= set(getattr(cls, "__slots__", ())) and all(n.isidentifier() for n in names))
    if not plain:
        return lambda w: cls(*msgspec.structs.astuple(w)[2:])
    scope = {"_new": object.__new__, "_cls": cls, **{f"_set{k}": cls.__dict__[n].__set__ for k, n in enumerate(names)}}
    body = "".join(f"    _set{k}(o, w.{n})\n" for k, n in enumerate(names))
    exec(f"def make(w):\n    o = _new(_cls)\n{body}    return o\n", scope)  # noqa: S102 - our own field names
    return scope["make"]


_last: dict[str, tuple[bytes, tuple]] = {}
_types: dict[str, type] = {}


def _type_of(topic: str) -> type:
    """The message type of ``topic`` (remembered); :class:`DecodeError` for an unknown topic."""
    cls = _types.get(topic)
    if cls is None:
        try:
            cls = registry.type_for_topic(topic)
        except (KeyError, TypeError) as exc:
            raise DecodeError(f"bad payload on {topic!r}: no message type is registered for this topic") from exc
        if len(_types) < 4096:  # (a bound: a topic template may match many names)
            _types[topic] = cls
    return cls


def _refuse_constant(name: str):
    raise TypeError(f"non-finite number {name}")


def decode(topic: str, payload: bytes):
    """JSON bytes on ``topic`` -> (message, seq, pub_ns). Raises :class:`DecodeError` on a bad payload."""
    hit = _last.get(topic)
    if hit is not None and hit[0] == payload:
        return hit[1]
    cls = _type_of(topic)
    dec, make = _decoder(cls)
    try:
        w = dec(payload)
        msg = make(w)
    except (msgspec.DecodeError, TypeError, ValueError) as exc:
        raise DecodeError(f"bad payload on {topic}: {exc}") from exc
    out = (msg, w.seq, w.pub_ns)
    if type(payload) is bytes:
        _last[topic] = (payload, out)
    return out


# ---------------------------------------------------------------------------- frames
def join_frame(payloads: list[bytes]) -> bytes:
    """Encoded payloads -> one frame (a single payload is its own frame, unchanged)."""
    return payloads[0] if len(payloads) == 1 else FRAME_SEP.join(payloads)


def frames(payloads: list[bytes]):
    """The frames that carry ``payloads`` in order, each within :data:`MAX_FRAME_BYTES` and
    :data:`MAX_FRAME_MESSAGES` (one frame, in every step this system has)."""
    if len(payloads) <= MAX_FRAME_MESSAGES and sum(map(len, payloads)) + len(payloads) <= MAX_FRAME_BYTES:
        yield join_frame(payloads)
        return
    part: list[bytes] = []
    size = 0
    for p in payloads:
        if part and (len(part) == MAX_FRAME_MESSAGES or size + len(p) + 1 > MAX_FRAME_BYTES):
            yield join_frame(part)
            part, size = [], 0
        part.append(p)
        size += len(p) + 1
    if part:
        yield join_frame(part)


def frame_len(frame: bytes) -> int:
    """How many payloads a frame carries (its lines)."""
    return frame.count(FRAME_SEP) + 1


def _check_frame(frame: bytes) -> int:
    n = frame.count(FRAME_SEP) + 1
    if len(frame) > MAX_FRAME_BYTES:
        raise FrameError(f"a frame of {len(frame)} bytes, more than {MAX_FRAME_BYTES}")
    if n > MAX_FRAME_MESSAGES:
        raise FrameError(f"a frame of {n} lines, more than {MAX_FRAME_MESSAGES}")
    return n


def split_frame(frame: bytes) -> list[bytes]:
    """A frame -> its payloads, in order. Raises :class:`FrameError` for an oversized frame."""
    if FRAME_SEP not in frame:
        if len(frame) > MAX_FRAME_BYTES:
            _check_frame(frame)
        return [frame]
    _check_frame(frame)
    return frame.split(FRAME_SEP)


def decode_frame(topic: str, frame: bytes) -> list:
    """A frame on ``topic`` -> one item per line, in order: ``(message, seq, pub_ns)``, or the
    :class:`DecodeError` of a line that does not decode (the others are still decoded).

    Raises :class:`FrameError` for an oversized frame and :class:`DecodeError` for a topic no
    message type is registered for. The last frame of every topic is remembered (as
    :func:`decode` does): a process's several subscribers share one decoding.
    """
    cls = _type_of(topic)
    if FRAME_SEP not in frame and len(frame) <= MAX_FRAME_BYTES:
        try:
            return [decode(topic, frame)]
        except DecodeError as exc:
            return [exc]
    hit = _last_frame.get(topic)
    if hit is not None and hit[0] == frame:
        return hit[1]
    n = _check_frame(frame)
    dec_lines, make = _lines_decoder(cls)
    try:
        if not _one_value_a_line(frame, n):
            raise ValueError("not one value a line")  # (values across lines, blank lines): line by line
        wires = dec_lines(frame)  # one call for the whole frame (every line good: the usual case)
        if len(wires) != n:
            raise ValueError("blank lines")  # decode_lines skips them: find the bad one line by line
        out = [(make(w), w.seq, w.pub_ns) for w in wires]
    except (msgspec.DecodeError, TypeError, ValueError):
        out = []
        for line in frame.split(FRAME_SEP):
            try:
                out.append(decode(topic, line))
            except DecodeError as exc:
                out.append(exc)
    if type(frame) is bytes:
        _last_frame[topic] = (frame, out)
    return out


_last_frame: dict[str, tuple[bytes, list]] = {}


def _one_value_a_line(frame: bytes, n: int) -> bool:
    """Whether the ``n`` lines of ``frame`` can only be ``n`` JSON values of one line each, so
    that one ``decode_lines`` over the frame (a stream of values, blind to line ends) decodes
    each line as :func:`decode` of it would: the frame begins with ``{``, ends with ``}``, and
    every newline stands between ``}`` and ``{`` (after a ``}`` inside a value JSON allows
    only ``,``, ``}`` or ``]``, so each such newline ends a value); a line holding two values
    then shows as more values than lines."""
    return frame[:1] == b"{" and frame[-1:] == b"}" and frame.count(b"}\n{") == n - 1


def frame_envelopes(topic: str, frame: bytes) -> list[tuple[int, int, int]] | None:
    """``(seq, pub_ns, t_ns)`` of each line of a frame, when every line is a valid encoded
    message of ``topic``'s type (:func:`decode` of each would succeed), checked by one decoding
    of the whole frame that builds no message; None when some line is not (or the frame does
    not have one value a line): then decode line by line to know which and why.

    Raises :class:`FrameError` for an oversized frame and :class:`DecodeError` for a topic no
    message type is registered for."""
    cls = _type_of(topic)
    n = _check_frame(frame)
    if not _one_value_a_line(frame, n):
        return None
    try:
        wires = _lines_decoder(cls)[0](frame)
    except (msgspec.DecodeError, TypeError, ValueError):
        return None
    if len(wires) != n:
        return None
    return [(w.seq, w.pub_ns, w.t_ns) for w in wires]


@lru_cache(maxsize=None)
def _lines_decoder(cls: type) -> tuple:
    dec, make = _decoder(cls)
    return dec.__self__.decode_lines, make
