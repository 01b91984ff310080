"""Authenticated uplink frame layout (CCSDS SDLS style), shared by ground and flight.

Layout (big-endian), after CCSDS 355.0-B (Space Data Link Security) authentication mode:
a security header, the frame data field, and a MAC trailer::

    header  (42 bytes)
      magic        4s   b"EPGU"
      version      B    FRAME_VERSION (1)
      flags        B    0 (reserved)
      key_id       16s  ASCII security-association / key identifier, NUL padded
      seq          Q    anti-replay sequence number (SDLS ARSN), 64-bit, strictly increasing
      t_ns         q    creation time (ns, the run's time scale)
      payload_len  I    length of the payload in bytes
    payload (payload_len bytes): UTF-8 JSON, sorted keys
    mac     (32 bytes): HMAC-SHA256(key, header || payload)

Everything but the key is public: a recorded run logs whole frames (the MAC included),
and a replay re-verifies them with the key supplied out of band (``interfaces.keys``);
the run manifest stores only ``key_fingerprint(key)`` so the replay can check it has the
right key.
"""
from __future__ import annotations

import hashlib
import hmac
import json
import math
import struct
from dataclasses import dataclass

MAGIC = b"EPGU"
FRAME_VERSION = 1
KEY_ID_LEN = 16
_HEADER = struct.Struct(">4sBB16sQqI")
HEADER_LEN = _HEADER.size
MAC_LEN = 32
MIN_FRAME_LEN = HEADER_LEN + MAC_LEN
MAX_PAYLOAD_LEN = 65536
MAX_SEQ = 2 ** 64 - 1

#: Fields every uplink payload must carry, and those of each spacecraft's elements.
PAYLOAD_FIELDS = ("schema", "target", "chaser")
ELEMENT_FIELDS = ("epoch_t_s", "a_m", "ex", "ey", "i_rad", "raan_rad", "u_rad", "sigma")
SIGMA_FIELDS = ("a_m", "ex", "ey", "i_rad", "raan_rad", "u_rad")
PAYLOAD_SCHEMA = 1

__all__ = ["FrameError", "FrameHeader", "pack_frame", "parse_frame", "compute_mac", "encode_payload",
           "decode_payload", "HEADER_LEN", "MAC_LEN", "MIN_FRAME_LEN", "FRAME_VERSION", "MAGIC"]


class FrameError(ValueError):
    """A frame that cannot be accepted; ``reason`` is a stable identifier (e.g. ``bad_mac``)."""

    def __init__(self, reason: str, text: str) -> None:
        super().__init__(text)
        self.reason = reason


@dataclass(frozen=True, slots=True)
class FrameHeader:
    version: int
    flags: int
    key_id: str
    seq: int
    t_ns: int
    payload_len: int


def compute_mac(key: bytes, authenticated: bytes) -> bytes:
    """HMAC-SHA256 of ``header || payload``."""
    return hmac.new(key, authenticated, hashlib.sha256).digest()


def _key_id_bytes(key_id: str) -> bytes:
    raw = key_id.encode("ascii")
    if not raw or len(raw) > KEY_ID_LEN or b"\0" in raw:
        raise ValueError(f"key_id must be 1..{KEY_ID_LEN} ASCII characters")
    return raw.ljust(KEY_ID_LEN, b"\0")


def pack_frame(key: bytes, key_id: str, seq: int, t_ns: int, payload: bytes, version: int = FRAME_VERSION) -> bytes:
    """``header || payload || HMAC-SHA256(key, header || payload)``."""
    if not 0 <= seq <= MAX_SEQ:
        raise ValueError("sequence number outside 64 bits")
    if len(payload) > MAX_PAYLOAD_LEN:
        raise ValueError("payload too long")
    header = _HEADER.pack(MAGIC, version, 0, _key_id_bytes(key_id), seq, int(t_ns), len(payload))
    body = header + payload
    return body + compute_mac(key, body)


def parse_frame(frame: bytes) -> tuple[FrameHeader, bytes, bytes, bytes]:
    """Split a frame into (header, payload, mac, authenticated bytes); checks structure only.

    Raises FrameError with reason ``too_short``, ``bad_magic``, ``bad_version`` or
    ``bad_length``. The MAC is *not* checked here.
    """
    if not isinstance(frame, (bytes, bytearray, memoryview)):
        raise FrameError("malformed", "frame is not bytes")
    frame = bytes(frame)
    if len(frame) < MIN_FRAME_LEN:
        raise FrameError("too_short", f"frame of {len(frame)} bytes, minimum {MIN_FRAME_LEN}")
    magic, version, flags, key_id_raw, seq, t_ns, plen = _HEADER.unpack_from(frame)
    if magic != MAGIC:
        raise FrameError("bad_magic", "not an EP-Gemini uplink frame")
    if version != FRAME_VERSION:
        raise FrameError("bad_version", f"frame version {version}, expected {FRAME_VERSION}")
    if HEADER_LEN + plen + MAC_LEN != len(frame):
        raise FrameError("bad_length", f"payload length field {plen} does not match frame length {len(frame)}")
    try:
        key_id = key_id_raw.rstrip(b"\0").decode("ascii")
    except UnicodeDecodeError:
        raise FrameError("malformed", "key_id not ASCII") from None
    header = FrameHeader(version, flags, key_id, seq, t_ns, plen)
    body = frame[: HEADER_LEN + plen]
    return header, frame[HEADER_LEN: HEADER_LEN + plen], frame[HEADER_LEN + plen:], body


def encode_payload(payload: dict) -> bytes:
    """Canonical JSON (sorted keys, no NaN/inf, compact) as UTF-8."""
    return json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False).encode("utf-8")


def _reject_constant(name: str):
    raise ValueError(f"non-finite constant {name}")


def _check_finite(obj, path: str) -> None:
    if isinstance(obj, bool):
        return
    if isinstance(obj, float) and not math.isfinite(obj):
        raise FrameError("non_finite", f"non-finite value at {path}")
    if isinstance(obj, dict):
        for k, v in obj.items():
            _check_finite(v, f"{path}.{k}")
    elif isinstance(obj, list):
        for j, v in enumerate(obj):
            _check_finite(v, f"{path}[{j}]")


def decode_payload(payload: bytes) -> dict:
    """Parse and validate an uplink payload.

    Raises FrameError with reason ``bad_json``, ``missing_field``, ``bad_field`` or
    ``non_finite``.
    """
    try:
        obj = json.loads(payload.decode("utf-8"), parse_constant=_reject_constant)
    except ValueError as exc:  # includes UnicodeDecodeError and JSONDecodeError
        if "non-finite" in str(exc):
            raise FrameError("non_finite", "payload contains NaN or Infinity") from None
        raise FrameError("bad_json", "payload is not UTF-8 JSON") from None
    if not isinstance(obj, dict):
        raise FrameError("bad_json", "payload is not a JSON object")
    for name in PAYLOAD_FIELDS:
        if name not in obj:
            raise FrameError("missing_field", f"payload lacks {name!r}")
    if obj["schema"] != PAYLOAD_SCHEMA:
        raise FrameError("bad_field", f"payload schema {obj['schema']!r}, expected {PAYLOAD_SCHEMA}")
    for sc in ("target", "chaser"):
        el = obj[sc]
        if not isinstance(el, dict):
            raise FrameError("bad_field", f"{sc} is not an object")
        for name in ELEMENT_FIELDS:
            if name not in el:
                raise FrameError("missing_field", f"{sc} lacks {name!r}")
        if not isinstance(el["sigma"], dict):
            raise FrameError("bad_field", f"{sc}.sigma is not an object")
        for name in SIGMA_FIELDS:
            if name not in el["sigma"]:
                raise FrameError("missing_field", f"{sc}.sigma lacks {name!r}")
        for name in ELEMENT_FIELDS[:-1]:
            if isinstance(el[name], bool) or not isinstance(el[name], (int, float)):
                raise FrameError("bad_field", f"{sc}.{name} is not a number")
        for name in SIGMA_FIELDS:
            v = el["sigma"][name]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise FrameError("bad_field", f"{sc}.sigma.{name} is not a number")
    _check_finite(obj, "payload")
    return obj
