"""Battery model against hand-computed energy balances (45 Wh, 14 W wings, 5 W bus, 20 W thruster)."""
import pytest

from flight.battery import Battery, BatteryParams

S = 1_000_000_000
P = BatteryParams(45.0, 0.5, 0.3, 5.0, 14.0, 0.0, 20.0)


def test_sunlit_charging_is_solar_minus_bus():
    b = Battery(P, 0)
    b.set_sunlit(0, 1.0)
    b.advance(3600 * S)
    assert b.energy_wh == pytest.approx(22.5 + 9.0)


def test_shadow_discharges_at_bus_load():
    b = Battery(P, 0)
    b.set_sunlit(0, 0.0)
    b.advance(1800 * S)
    assert b.energy_wh == pytest.approx(22.5 - 2.5)


def test_firing_drains_bus_plus_thruster_with_wings_off_sun():
    b = Battery(P, 0)
    b.set_sunlit(0, 1.0)
    b.add_firing(0, 900 * S)
    b.advance(900 * S)
    assert b.energy_wh == pytest.approx(22.5 - 25.0 * 0.25)


def test_partial_firing_interval_and_clamp_at_capacity():
    b = Battery(P, 0)
    b.set_sunlit(0, 1.0)
    b.add_firing(1800 * S, 2700 * S)
    b.advance(3600 * S)   # 0.75 h charging at +9 W, 0.25 h firing at -25 W
    assert b.energy_wh == pytest.approx(22.5 + 9 * 0.75 - 25 * 0.25)
    b.advance(40 * 3600 * S)
    assert b.soc == 1.0


def test_penumbra_scales_solar_input():
    b = Battery(P, 0)
    b.set_sunlit(0, 0.5)
    b.advance(3600 * S)
    assert b.energy_wh == pytest.approx(22.5 + 14 * 0.5 - 5)


def test_prediction_of_a_firing_end():
    b = Battery(P, 0)
    b.set_sunlit(0, 1.0)
    start, end = b.predict_soc(0, 900)
    assert start == pytest.approx(0.5)
    assert end == pytest.approx(0.5 - 6.25 / 45)


def test_no_illumination_yet_means_no_charge_assumed():
    b = Battery(P, 0)
    start, _ = b.predict_soc(3600 * S, 60)
    assert start == pytest.approx((22.5 - 5.0) / 45)
