"""Simulated-time helpers: ISO-8601 UTC <-> integer UTC nanoseconds since 1970 (POSIX).

The one home of the time units (``NS_PER_S``, ``NS_PER_DAY``) and of ISO time parsing.
POSIX time has no leap seconds; over a run (no leap second has been inserted since
2016-12-31) the simulator treats UTC seconds as SI seconds. Time scales for physics
(TAI, TT, UT1) are in :mod:`interfaces.astro.timescales`.
"""
from __future__ import annotations

import datetime as _dt
import re

NS_PER_S = 1_000_000_000
NS_PER_DAY = 86_400 * NS_PER_S

#: Fractional seconds after ``hh:mm:ss``, kept apart so that nanoseconds survive
#: (``datetime`` holds microseconds only).
_FRACTION = re.compile(r"(\d\d:\d\d:\d\d)[.,](\d+)")


def iso_to_ns(text: str) -> int:
    """'2024-06-01T00:00:00Z' -> 1717200000000000000 (UTC ns since 1970).

    Any ISO-8601 date-time with a time zone (``Z`` or ``+hh:mm``); fractional seconds to the
    nanosecond (digits beyond the ninth are cut). A time without a zone is refused.
    """
    s = text.strip()
    if s.endswith("Z"):
        s = s[:-1] + "+00:00"
    frac_ns = 0
    m = _FRACTION.search(s)
    if m:
        frac_ns = int((m.group(2) + "000000000")[:9])
        s = s[:m.start()] + m.group(1) + s[m.end():]
    t = _dt.datetime.fromisoformat(s)
    if t.tzinfo is None:
        raise ValueError(f"time {text!r} has no time zone; write it as UTC with a trailing Z")
    t = t.astimezone(_dt.timezone.utc)
    whole = int(_dt.datetime(t.year, t.month, t.day, t.hour, t.minute, t.second, tzinfo=_dt.timezone.utc).timestamp())
    return whole * NS_PER_S + frac_ns


def ns_to_iso(t_ns: int) -> str:
    s, ns = divmod(int(t_ns), NS_PER_S)
    base = _dt.datetime.fromtimestamp(s, tz=_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S")
    return f"{base}.{ns:09d}Z" if ns else f"{base}Z"
