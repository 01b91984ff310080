"""Typed guidance settings: one field per scenario key, defaults, SI views, bad input."""
import math

import pytest

from flight.guidance.config import DAY_NS, ECorMode, GuidanceConfig
from interfaces.scenario import MISSION_SCHEMA, default_path, load


def test_fields_are_exactly_the_scenario_schema_keys():
    schema_keys = {k.rstrip("?") for k in MISSION_SCHEMA["flight"]["guidance?"]}
    assert set(GuidanceConfig.__dataclass_fields__) == schema_keys


def test_none_and_empty_give_the_defaults_and_the_default_scenario_parses():
    assert GuidanceConfig.from_mapping(None) == GuidanceConfig() == GuidanceConfig.from_mapping({})
    cfg = GuidanceConfig.from_mapping(load(default_path()).data["flight"]["guidance"])
    assert cfg.e_cor_mode is ECorMode.PAIR and cfg.double_duty is True and isinstance(cfg.min_burn_s, int)


def test_values_are_converted_and_si_views_follow_the_units_in_the_names():
    cfg = GuidanceConfig.from_mapping({"e_cor_mode": "paper", "raan_phase_days": 30, "i_tol_deg": 0.0015,
                                       "setup_lead_days": 1.5, "approach_reserve_km": 25})
    assert cfg.e_cor_mode is ECorMode.PAPER
    assert cfg.raan_phase_s == 30 * 86400.0 and cfg.approach_reserve_m == 25_000.0
    assert cfg.i_tol_rad == pytest.approx(0.0015 * math.pi / 180.0, rel=1e-15)
    assert cfg.setup_lead_ns == 3 * DAY_NS // 2


@pytest.mark.parametrize("raw", [{"no_such_key": 1}, {"e_cor_mode": "triple"}, {"double_duty": "yes"},
                                 {"min_burn_s": 2.5}, {"da_tol_m": "six"}])
def test_bad_input_is_one_line_value_error(raw):
    with pytest.raises(ValueError) as exc:
        GuidanceConfig.from_mapping(raw)
    assert "\n" not in str(exc.value) and "flight.guidance" in str(exc.value)


def test_config_is_frozen():
    with pytest.raises(AttributeError):
        GuidanceConfig().da_tol_m = 1.0


def test_keeping_fields_are_the_schema_keys_and_absent_means_off():
    from flight.guidance.config import KeepingConfig

    schema_keys = {k.rstrip("?") for k in MISSION_SCHEMA["flight"]["keeping?"]}
    assert set(KeepingConfig.__dataclass_fields__) == schema_keys
    assert KeepingConfig.from_mapping(None).enabled is False
    on = KeepingConfig.from_mapping(load(default_path()).data["flight"]["keeping"])
    assert on.enabled and on.min_rw_separation_m == on.min_rw_separation_km * 1000.0
    assert on.avoid_drift_m_s == pytest.approx(on.avoid_drift_km_per_day * 1000.0 / 86400.0, rel=1e-15)
    assert KeepingConfig.from_mapping({"enabled": True, "reset_vector": "e"}).reset_vector.value == "e"


@pytest.mark.parametrize("raw", [{"enabled": "yes"}, {"nope": 1}, {"enabled": True, "da_tol_m": -1.0},
                                 {"enabled": True, "reset_vector": "x"}])
def test_bad_keeping_input_is_one_line_value_error(raw):
    from flight.guidance.config import KeepingConfig

    with pytest.raises(ValueError) as exc:
        KeepingConfig.from_mapping(raw)
    assert "\n" not in str(exc.value) and "flight.keeping" in str(exc.value)
