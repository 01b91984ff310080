"""ISO-8601 UTC <-> POSIX nanoseconds against values computed by hand (and datetime's own)."""
import datetime as dt

import pytest

from interfaces.timeutil import NS_PER_DAY, NS_PER_S, iso_to_ns, ns_to_iso


def test_epoch_of_the_scenarios():
    # 2024-06-01 is day 19875 since 1970-01-01 (54 years with 13 leap days: 54*365 + 13 + 152)
    assert iso_to_ns("2024-06-01T00:00:00Z") == 19875 * NS_PER_DAY == 1717200000 * NS_PER_S


def test_fractions_keep_nanoseconds_and_offsets_convert():
    assert iso_to_ns("1970-01-01T00:00:00.5Z") == 500_000_000
    assert iso_to_ns("1970-01-01T00:00:01.123456789Z") == 1_123_456_789
    assert iso_to_ns("1970-01-01T02:00:00.000000001+02:00") == 1
    ref = dt.datetime(2024, 6, 1, 12, 30, 15, 250000, tzinfo=dt.timezone.utc)
    assert iso_to_ns("2024-06-01T12:30:15.25Z") == int(ref.timestamp()) * NS_PER_S + 250_000_000


def test_round_trip_and_no_zone_refused():
    for t in (0, 1, 1717200000 * NS_PER_S + 999_999_999):
        assert iso_to_ns(ns_to_iso(t)) == t
    with pytest.raises(ValueError, match="no time zone"):
        iso_to_ns("2024-06-01T00:00:00")
