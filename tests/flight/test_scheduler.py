"""Firing rules (AAS 23-296): one axis, <= 15 min, one orbit of charging, battery above minimum."""
from flight.battery import Battery, BatteryParams
from flight.scheduler import BurnRequest, FiringScheduler

S = 1_000_000_000
PERIOD_S = 5736.0
PARAMS = BatteryParams(45.0, 1.0, 0.3, 5.0, 14.0, 0.0, 20.0)


def make(now=0, soc=1.0):
    b = Battery(PARAMS, now)
    b.energy_wh = soc * PARAMS.capacity_wh
    return FiringScheduler(900.0, 1.0, 0.3, soc_margin=0.0), b


def req(start_s, dur=600, axis="S", sign=1):
    return BurnRequest("u_cor", axis, sign, int(start_s * S), dur)


def test_valid_request_is_accepted():
    s, b = make()
    assert s.check(req(100), 0, PERIOD_S, b).ok


def test_axis_must_be_one_of_rsw_with_unit_sign():
    s, b = make()
    assert s.check(req(100, axis="X"), 0, PERIOD_S, b).rule == "axis"
    assert s.check(req(100, sign=2), 0, PERIOD_S, b).rule == "axis"


def test_firing_longer_than_15_minutes_is_refused():
    s, b = make()
    assert s.check(req(100, dur=901), 0, PERIOD_S, b).rule == "max_firing"
    assert s.check(req(100, dur=900), 0, PERIOD_S, b).ok


def test_zero_length_and_past_firings_are_refused():
    s, b = make()
    assert s.check(req(100, dur=0), 0, PERIOD_S, b).rule == "min_firing"
    assert s.check(req(10), 20 * S, PERIOD_S, b).rule == "in_past"


def test_one_pending_firing_at_a_time():
    s, b = make()
    s.commit(req(100))
    assert s.check(req(100 + 700 + PERIOD_S), 0, PERIOD_S, b).rule == "pending"


def test_one_full_orbit_of_charging_between_firings():
    s, b = make()
    s.commit(req(100, dur=600))
    s.firing_done(700 * S)
    # next start must be >= 700 s + one period
    assert s.check(req(700 + PERIOD_S - 1), 800 * S, PERIOD_S, b).rule == "charging_gap"
    assert s.check(req(700 + PERIOD_S), 800 * S, PERIOD_S, b).ok


def test_battery_must_end_above_minimum():
    # 900 s at 25 W load, no solar while firing: 6.25 Wh = 13.9 % of 45 Wh
    s, b = make(soc=0.43)
    v = s.check(req(0, dur=900), 0, PERIOD_S, b)
    assert not v.ok and v.rule == "battery"
    s, b = make(soc=0.45)
    assert s.check(req(0, dur=900), 0, PERIOD_S, b).ok


def test_refusals_are_counted():
    s, b = make()
    s.check(req(100, dur=5000), 0, PERIOD_S, b)
    s.check(req(100, axis="Q"), 0, PERIOD_S, b)
    assert s.refusals == 2
