"""Flight side of the authenticated uplink: frame verification with anti-replay.

``UplinkVerifier(key, window, max_age_ns)`` checks each frame (``interfaces.uplink_frame``)
in this order and answers exactly once, accepted or rejected with a stable reason:

1. structure: ``too_short``, ``bad_magic``, ``bad_version``, ``bad_length``, ``malformed``;
2. key: ``no_key`` (verifier holds no key), ``unknown_key`` (key_id differs);
3. authentication: ``bad_mac`` (HMAC-SHA256 over header || payload, constant-time compare);
4. anti-replay (SDLS ARSN window): ``replay`` if seq <= the last accepted sequence number,
   ``out_of_window`` if seq > last + window;
5. freshness: ``stale`` if now - t_ns > max_age_ns, ``future`` if t_ns - now > max_age_ns;
6. payload: ``bad_json``, ``missing_field``, ``bad_field``, ``non_finite``.

Authentication comes before anything is read from the payload, and the sequence state
only advances on acceptance. Each rejection increments ``counters[reason]`` and queues an
``EventMsg`` (``drain_events``), as do acceptances (info). The key is never logged: the
repr and events show only ``key_fingerprint(key)``.

Replay: a recording logs the frames; ``UplinkVerifier.for_replay(fingerprint, window,
max_age_ns)`` loads the key from ``$EPG_UPLINK_KEY`` or a key file
(``interfaces.keys.load_uplink_key``), checks it against the manifest's fingerprint and
re-verifies the same frames with the same time stamps, giving the same answers.
"""
from __future__ import annotations

import hmac

from interfaces.keys import check_key_fingerprint, key_fingerprint, load_uplink_key
from interfaces.messages import EventMsg
from interfaces.uplink_frame import FrameError, compute_mac, decode_payload, parse_frame

REASONS = ("too_short", "bad_magic", "bad_version", "bad_length", "malformed", "no_key", "unknown_key",
           "bad_mac", "replay", "out_of_window", "stale", "future", "bad_json", "missing_field",
           "bad_field", "non_finite")

__all__ = ["UplinkVerifier", "REASONS", "key_fingerprint"]


class UplinkVerifier:
    """Verifies uplink frames; see the module docstring for the checks and their reasons.

    Parameters
    ----------
    key : bytes or None
        HMAC key; None rejects every frame with ``no_key``.
    window : int
        Anti-replay window: accept seq in (last, last + window].
    max_age_ns : int
        Maximum |now - creation time| (ns).
    key_id : str, optional
        If given, frames must carry this key id.
    last_seq : int
        Last accepted sequence number at start (0: the first frame may be 1..window).
    """

    def __init__(self, key: bytes | None, window: int, max_age_ns: int, key_id: str | None = None,
                 last_seq: int = 0) -> None:
        if window < 1:
            raise ValueError("window must be >= 1")
        if max_age_ns <= 0:
            raise ValueError("max_age_ns must be > 0")
        self._key = bytes(key) if key is not None else None
        self.window = int(window)
        self.max_age_ns = int(max_age_ns)
        self.key_id = key_id
        self.fingerprint = key_fingerprint(self._key) if self._key is not None else None
        self.reset(last_seq)

    @classmethod
    def for_replay(cls, fingerprint: str, window: int, max_age_ns: int, key_id: str | None = None,
                   env_var: str = "EPG_UPLINK_KEY", key_file=None, last_seq: int = 0) -> "UplinkVerifier":
        """Verifier for re-verifying a recording: key from env/key file, checked against its fingerprint."""
        key = load_uplink_key(env_var=env_var, key_file=key_file)
        if not check_key_fingerprint(key, fingerprint):
            raise ValueError("the supplied uplink key does not match the recording's key fingerprint")
        return cls(key, window, max_age_ns, key_id=key_id, last_seq=last_seq)

    def reset(self, last_seq: int = 0) -> None:
        self.last_seq = int(last_seq)
        self.counters = {"accepted": 0, **{r: 0 for r in REASONS}}
        self._events: list = []

    def __repr__(self) -> str:
        return (f"UplinkVerifier(fingerprint={self.fingerprint}, window={self.window}, "
                f"max_age_ns={self.max_age_ns}, last_seq={self.last_seq})")

    @property
    def rejected(self) -> int:
        return sum(v for k, v in self.counters.items() if k != "accepted")

    def drain_events(self) -> list:
        """Events queued since the last call (EventMsg, source 'flight')."""
        out, self._events = self._events, []
        return out

    def _reject(self, now_ns: int, reason: str, text: str):
        self.counters[reason] += 1
        self._events.append(EventMsg(int(now_ns), "flight", "warning", f"tc_rejected_{reason}", text))
        return False, reason, None

    def verify(self, frame_bytes: bytes, now_ns: int) -> tuple[bool, str, dict | None]:
        """``(accepted, reason, payload)``; reason is ``"accepted"`` on success."""
        try:
            header, payload, mac, body = parse_frame(frame_bytes)
        except FrameError as exc:
            return self._reject(now_ns, exc.reason, f"uplink frame rejected: {exc}")
        if self._key is None:
            return self._reject(now_ns, "no_key", f"uplink frame seq {header.seq} rejected: no key configured")
        if self.key_id is not None and header.key_id != self.key_id:
            return self._reject(now_ns, "unknown_key", f"uplink frame seq {header.seq} rejected: unknown key id")
        if not hmac.compare_digest(compute_mac(self._key, body), mac):
            return self._reject(now_ns, "bad_mac", f"uplink frame seq {header.seq} rejected: bad MAC")
        if header.seq <= self.last_seq:
            return self._reject(now_ns, "replay",
                                f"uplink frame seq {header.seq} rejected: replay (last accepted {self.last_seq})")
        if header.seq > self.last_seq + self.window:
            return self._reject(now_ns, "out_of_window",
                                f"uplink frame seq {header.seq} rejected: outside window {self.window} "
                                f"after {self.last_seq}")
        age_ns = int(now_ns) - header.t_ns
        if age_ns > self.max_age_ns:
            return self._reject(now_ns, "stale", f"uplink frame seq {header.seq} rejected: stale by {age_ns} ns")
        if -age_ns > self.max_age_ns:
            return self._reject(now_ns, "future",
                                f"uplink frame seq {header.seq} rejected: created {-age_ns} ns in the future")
        try:
            obj = decode_payload(payload)
        except FrameError as exc:
            return self._reject(now_ns, exc.reason, f"uplink frame seq {header.seq} rejected: {exc}")
        self.last_seq = header.seq
        self.counters["accepted"] += 1
        self._events.append(EventMsg(int(now_ns), "flight", "info", "tc_accepted",
                                     f"uplink frame seq {header.seq} accepted"))
        return True, "accepted", obj
