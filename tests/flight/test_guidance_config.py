"""Typed guidance settings: one field per scenario key, defaults, SI views; bad input is the
scenario loader's (the one validator) and is refused there in one line."""
import dataclasses
import math

import pytest

from flight.guidance.config import DAY_NS, ECorMode, GuidanceConfig, KeepingConfig
from interfaces import scenario as sc
from interfaces.scenario_config import GuidanceSection, KeepingSection, build


def test_fields_are_exactly_the_scenario_keys():
    assert set(GuidanceConfig.__dataclass_fields__) == {f.name for f in dataclasses.fields(GuidanceSection)}
    assert set(KeepingConfig.__dataclass_fields__) == {f.name for f in dataclasses.fields(KeepingSection)}


def test_none_and_empty_give_the_defaults_and_the_default_scenario_parses():
    assert GuidanceConfig.from_section(None) == GuidanceConfig() == GuidanceConfig.from_section(build(GuidanceSection, {}))
    cfg = GuidanceConfig.from_section(sc.load(sc.default_path()).config.flight.guidance)
    assert cfg.e_cor_mode is ECorMode.PAIR and cfg.double_duty is True and isinstance(cfg.min_burn_s, int)


def test_values_are_converted_and_si_views_follow_the_units_in_the_names():
    section = build(GuidanceSection, {"e_cor_mode": "paper", "raan_phase_days": 30, "i_tol_deg": 0.0015,
                                      "setup_lead_days": 1.5, "approach_reserve_km": 25})
    cfg = GuidanceConfig.from_section(section)
    assert cfg.e_cor_mode is ECorMode.PAPER
    assert cfg.raan_phase_s == 30 * 86400.0 and cfg.approach_reserve_m == 25_000.0
    assert cfg.i_tol_rad == pytest.approx(0.0015 * math.pi / 180.0, rel=1e-15)
    assert cfg.setup_lead_ns == 3 * DAY_NS // 2


@pytest.mark.parametrize("section,raw", [
    ("guidance", "no_such_key: 1"), ("guidance", "e_cor_mode: triple"), ("guidance", "double_duty: 'yes'"),
    ("guidance", "min_burn_s: 2.5"), ("guidance", "da_tol_m: six"),
    ("keeping", "enabled: 'yes'"), ("keeping", "nope: 1"), ("keeping", "{enabled: true, da_tol_m: -1.0}"),
    ("keeping", "{enabled: true, reset_vector: x}"),
])
def test_bad_settings_are_refused_by_the_loader_in_one_line(tmp_path, section, raw):
    body = raw if raw.startswith("{") else "{" + raw + "}"
    path = tmp_path / "bad.yaml"
    path.write_text(f"base: ep_gemini\nflight:\n  {section}: {body}\n", encoding="utf-8")
    with pytest.raises(sc.ScenarioError) as exc:
        sc.load(path)
    assert "\n" not in str(exc.value) and f"flight.{section}" in str(exc.value)


def test_config_is_frozen():
    with pytest.raises(AttributeError):
        GuidanceConfig().da_tol_m = 1.0


def test_keeping_absent_means_off_and_si_views():
    assert KeepingConfig.from_section(None).enabled is False
    on = KeepingConfig.from_section(sc.load(sc.default_path()).config.flight.keeping)
    assert on.enabled and on.min_rw_separation_m == on.min_rw_separation_km * 1000.0
    assert on.avoid_drift_m_s == pytest.approx(on.avoid_drift_km_per_day * 1000.0 / 86400.0, rel=1e-15)
    assert KeepingConfig.from_section(build(KeepingSection, {"enabled": True, "reset_vector": "e"})).reset_vector.value == "e"
