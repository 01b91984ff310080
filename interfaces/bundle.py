"""Bundles: what one process sends one receiver in one step, as one zenoh publication.

Over zenoh each publication costs its receiver a Python thread wake-up and a GIL hand-over
(~35-80 us of CPU, whatever its size), so a process sends, at the end of each step, one
bundle per receiver that consumes something of that step, on the key
``epg/<sender>/to/<receiver>`` (:data:`KEY`), instead of one publication per topic to
every subscriber (a 101-day run: ~55,000 receptions instead of ~134,000).

Receivers (:data:`RECEIVERS`): ``sim``, ``flight`` and ``ground`` get the topics their
components take as input (``interfaces.component.input_topics``, plus the clock and the run
end for the participants), ``recorder`` gets everything, ``watch`` (a progress display) the
clock and the run end. In a run the participants send the recorder's copy to ``sim``, which
relays each of their bundles, unchanged, as a section named by the bundle's own key in its
next bundle to the recorder; the recorder unpacks such a section as that sender's bundle. The in-process bus has no bundles: they are a transport's framing,
below the frames and messages (:mod:`interfaces.codec`), which they carry unchanged.

Encoded form (bundle format 1), readable in a zenoh command-line subscriber::

    [["epg/sim/clock",812],["epg/sim/gnss/chaser",5203]]\\n<812 bytes><5203 bytes>

a JSON header line of sections ``[topic, bytes]``, then each section's frame, in order (a
topic may come more than once: a frame cut by the codec's bounds). A receiver refuses a
bundle whole (:class:`BundleError`) that is malformed, larger than :data:`MAX_BUNDLE_BYTES`,
holds more than :data:`MAX_SECTIONS` sections or a topic longer than :data:`MAX_TOPIC_CHARS`,
or whose lengths do not add up; and, one
section at a time, a section on a topic its sender does not own (``owner`` below): the
router's access control lets a process put only on ``epg/<itself>/**``, and this check
carries that rule to the topics inside.
"""
from __future__ import annotations

import msgspec

#: The key of a bundle from ``src`` to ``dst``.
KEY = "epg/{src}/to/{dst}"
#: Who bundles are addressed to (a process listens on ``epg/*/to/<one of these>``).
RECEIVERS = ("sim", "flight", "ground", "recorder", "watch")
#: A bundle larger than this is refused whole (a step's output is ~10-100 kB).
MAX_BUNDLE_BYTES = 64 << 20
#: A bundle with more sections than this is refused whole.
MAX_SECTIONS = 10_000
#: A bundle naming a topic longer than this is refused whole (topics here are ~30 characters).
MAX_TOPIC_CHARS = 256
FORMAT_VERSION = 1

__all__ = ["BundleError", "FORMAT_VERSION", "KEY", "MAX_BUNDLE_BYTES", "MAX_SECTIONS", "MAX_TOPIC_CHARS", "RECEIVERS",
           "key", "pack", "sender_of", "unpack"]


class BundleError(ValueError):
    """A bundle refused whole (malformed header, bounds, lengths that do not add up)."""


_encode_header = msgspec.json.Encoder().encode
_decode_header = msgspec.json.Decoder(list[tuple[str, int]]).decode


def key(src: str, dst: str) -> str:
    return KEY.format(src=src, dst=dst)


def sender_of(bundle_key: str) -> tuple[str, str] | None:
    """(sender, receiver) of a bundle key ``epg/<src>/to/<dst>``, or None for another key."""
    parts = bundle_key.split("/")
    if len(parts) == 4 and parts[0] == "epg" and parts[2] == "to":
        return parts[1], parts[3]
    return None


def pack(sections: list[tuple[str, bytes]]) -> bytes:
    """[(topic, frame), ...] -> one bundle (sections in order)."""
    header = _encode_header([(t, len(f)) for t, f in sections])
    return b"".join([header, b"\n", *(f for _, f in sections)])


def unpack(bundle: bytes) -> list[tuple[str, bytes]]:
    """One bundle -> [(topic, frame), ...] in order; :class:`BundleError` if refused whole."""
    if len(bundle) > MAX_BUNDLE_BYTES:
        raise BundleError(f"a bundle of {len(bundle)} bytes, more than {MAX_BUNDLE_BYTES}")
    end = bundle.find(b"\n")
    if end < 0:
        raise BundleError("no header line")
    try:
        sections = _decode_header(bundle[:end])
    except msgspec.DecodeError as exc:
        raise BundleError(f"bad header: {exc}") from None
    if len(sections) > MAX_SECTIONS:
        raise BundleError(f"{len(sections)} sections, more than {MAX_SECTIONS}")
    at = end + 1
    out = []
    for topic, n in sections:
        if len(topic) > MAX_TOPIC_CHARS:
            raise BundleError(f"a topic of {len(topic)} characters, more than {MAX_TOPIC_CHARS}")
        if n < 0:
            raise BundleError(f"section {topic!r} of {n} bytes")
        out.append((topic, bundle[at:at + n]))
        at += n
    if at != len(bundle):
        raise BundleError(f"the sections add up to {at - end - 1} bytes, the bundle carries {len(bundle) - end - 1}")
    return out
