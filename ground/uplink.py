"""Ground side of the authenticated uplink: payload of mean elements and frame building.

Frames follow ``interfaces.uplink_frame`` (SDLS-style header, JSON payload, HMAC-SHA256
trailer). The builder holds the key (bytes, configured, never logged: its repr shows the
fingerprint only) and a strictly increasing 64-bit sequence number. The sequence number
and creation time travel in the authenticated header, so a recorded run (which logs whole
frames, never the key) can be re-verified by replay with the key supplied out of band.
"""
from __future__ import annotations

import math

from interfaces.keys import key_fingerprint
from interfaces.uplink_frame import MAX_SEQ, PAYLOAD_SCHEMA, SIGMA_FIELDS, encode_payload, pack_frame

__all__ = ["UplinkBuilder", "elements_payload", "build_payload"]


def elements_payload(estimate) -> dict:
    """JSON-ready dict of one spacecraft's mean elements, epoch and 1-sigma.

    ``estimate`` is a ``ground.estimation.MeanEstimate`` or a dict with the same keys as
    ``MeanEstimate.to_dict()`` (``epoch_t_s, a_m, ex, ey, i_rad, raan_rad, u_rad`` and
    ``sigma`` with ``a_m, ex, ey, i_rad, raan_rad, u_rad`` or ``alpha_rad``).
    """
    d = estimate.to_dict() if hasattr(estimate, "to_dict") else dict(estimate)
    sigma = dict(d["sigma"])
    if "u_rad" not in sigma and "alpha_rad" in sigma:
        sigma["u_rad"] = sigma.pop("alpha_rad")
    out = {k: float(d[k]) for k in ("epoch_t_s", "a_m", "ex", "ey", "i_rad", "raan_rad", "u_rad")}
    for k in ("e", "argp_rad", "M_rad", "a_dot_m_s"):
        if k in d:
            out[k] = float(d[k])
    if "n_fixes" in d:
        out["n_fixes"] = int(d["n_fixes"])
    out["sigma"] = {k: float(v) for k, v in sigma.items()}
    missing = [k for k in SIGMA_FIELDS if k not in out["sigma"]]
    if missing:
        raise ValueError(f"estimate sigma lacks {', '.join(missing)}")
    bad = [k for k, v in out.items() if isinstance(v, float) and not math.isfinite(v)]
    bad += [f"sigma.{k}" for k, v in out["sigma"].items() if not math.isfinite(v)]
    if bad:
        raise ValueError(f"non-finite estimate field(s): {', '.join(bad)}")
    return out


def build_payload(target, chaser) -> dict:
    """The uplink payload: schema version and both spacecraft's mean elements."""
    return {"schema": PAYLOAD_SCHEMA, "target": elements_payload(target), "chaser": elements_payload(chaser)}


class UplinkBuilder:
    """Builds authenticated uplink frames with a monotonically increasing sequence number.

    Parameters
    ----------
    key : bytes
        HMAC-SHA256 key (>= 16 bytes). Never logged.
    key_id : str
        Key / security-association identifier (1..16 ASCII characters), in the header.
    first_seq : int
        Sequence number of the first frame (>= 1; the flight verifier starts at 0).
    """

    __slots__ = ("_key", "key_id", "_next_seq", "fingerprint")

    def __init__(self, key: bytes, key_id: str, first_seq: int = 1) -> None:
        if not isinstance(key, (bytes, bytearray)) or len(key) < 16:
            raise ValueError("uplink key must be at least 16 bytes")
        if not 1 <= first_seq <= MAX_SEQ:
            raise ValueError("first_seq must be in 1 .. 2**64-1")
        self._key = bytes(key)
        self.key_id = key_id
        self._next_seq = int(first_seq)
        self.fingerprint = key_fingerprint(self._key)

    def __repr__(self) -> str:
        return f"UplinkBuilder(key_id={self.key_id!r}, fingerprint={self.fingerprint}, next_seq={self._next_seq})"

    @property
    def next_seq(self) -> int:
        return self._next_seq

    def build(self, t_ns: int, target, chaser) -> tuple[int, bytes]:
        """``(seq, frame_bytes)`` for the mean elements of target and chaser, created at ``t_ns``."""
        return self.build_raw(t_ns, encode_payload(build_payload(target, chaser)))

    def build_raw(self, t_ns: int, payload: bytes) -> tuple[int, bytes]:
        """Frame around given payload bytes (tests and tools); consumes a sequence number."""
        seq = self._next_seq
        if seq > MAX_SEQ:
            raise OverflowError("uplink sequence number exhausted: re-key")
        frame = pack_frame(self._key, self.key_id, seq, int(t_ns), payload)
        self._next_seq = seq + 1
        return seq, frame
