"""interfaces.faults: schema errors name file and key; draws are seeded, independent, distributed as declared."""
import math

import numpy as np
import pytest
from scipy import stats

from interfaces import faults as F
from interfaces.scenario import ScenarioError, default_path, parse

MISSION = default_path().read_text()


def _with(extra: str) -> str:
    return MISSION + "\n" + extra


@pytest.mark.parametrize("extra, message", [
    ("faults: [{kind: warp_drive}]", "x.yaml: faults[0].kind: must be one of"),
    ("faults: [{kind: degraded, start_days: 1.0}]", "x.yaml: faults[0].level_fraction: missing"),
    ("faults: [{kind: degraded, start_days: 1.0, level_fraction: 1.5}]",
     "x.yaml: faults[0].level_fraction: must be in [0.0, 1.0], got 1.5"),
    ("faults: [{kind: stuck_off, start_days: 2.0, end_days: 1.0}]", "x.yaml: faults[0].end_days: must be > start_days"),
    ("faults: [{kind: misfire, burns: [1], colour: red}]", "x.yaml: faults[0].colour: unknown key for kind misfire"),
    ("faults: [{kind: misfire, burns: [-1]}]", "x.yaml: faults[0].burns: must be a list of integers >= 0"),
    ("faults: [{kind: gnss_outage, spacecraft: moon, start_days: 0, end_days: 1}]", "faults[0].spacecraft: must be one of"),
    ("faults: {kind: misfire}", "x.yaml: faults: must be a list"),
    ("faults: [{kind: thruster_loss, start_days: 1.0, reports: maybe}]",
     "x.yaml: faults[0].reports: must be one of actual, commanded"),
    ("faults: [{kind: degraded, start_days: 1.0, level_fraction: 0.5, reports: commanded}]",
     "x.yaml: faults[0].reports: unknown key for kind degraded"),
    ("dispersions: {per_run: {chaser.colour: {sigma: 1}}}", "x.yaml: dispersions.per_run.chaser.colour: unknown key"),
    ("dispersions: {per_run: {chaser.mass_kg: {sigma: -1}}}", "dispersions.per_run.chaser.mass_kg.sigma: must be a number >= 0"),
    ("dispersions: {per_run: {chaser.cd: {sigma_fraction: 0.5}}}", "chaser.cd.sigma_fraction: must be <= 1/3"),
    ("dispersions: {per_run: {force_model.drag.f107_sfu: {uniform: [250, 70]}}}", "f107_sfu.uniform: must be [LO, HI]"),
    ("dispersions: {per_run: {force_model.drag.f107_sfu: {uniform: [10, 900]}}}", "f107_sfu.uniform: must lie in [0.0, 400.0]"),
    ("dispersions: {per_run: {chaser.cd: {poisson: 3}}}", "chaser.cd.poisson: unknown distribution"),
    ("dispersions: {per_firing: {thruster.pointing_sigma_deg: 45}}", "thruster.pointing_sigma_deg: must be a number in [0.0, 30.0]"),
    ("dispersions: {per_lunar_cycle: {}}", "x.yaml: dispersions.per_lunar_cycle: unknown key"),
    ("faults: [{kind: attitude_drag, spacecraft: target, charging_drag_area_m2: 0.04, firing_drag_area_m2: 0.01}]",
     "x.yaml: faults[0].spacecraft: must be chaser (only the chaser fires)"),
    ("faults: [{kind: attitude_drag, spacecraft: chaser, charging_drag_area_m2: 0.04}]",
     "x.yaml: faults[0].firing_drag_area_m2: missing"),
    ("faults: [{kind: attitude_drag, spacecraft: chaser, charging_drag_area_m2: -0.04, firing_drag_area_m2: 0.01}]",
     "x.yaml: faults[0].charging_drag_area_m2: must be in [0.0, 10.0], got -0.04"),
    ("faults: [{kind: attitude_drag, spacecraft: chaser, charging_drag_area_m2: 0.04, firing_drag_area_m2: 0.01,"
     " firing_srp_area_m2: big}]", "x.yaml: faults[0].firing_srp_area_m2: must be a number"),
    ("faults: [{kind: uplink_errors, delay_probability: 0.1}]", "x.yaml: faults[0].delay_max_s: must be > 0 when"),
    ("faults: [{kind: uplink_errors, delay_probability: 1.5, delay_max_s: 60}]",
     "x.yaml: faults[0].delay_probability: must be in [0.0, 1.0], got 1.5"),
    ("faults: [{kind: uplink_errors, delay_probability: 0.1, delay_max_s: 1000000000}]",
     "x.yaml: faults[0].delay_max_s: must be in [0.0, 2592000.0]"),
    ("dispersions: {per_contact: {ground.contact_start_sigma_s: -5}}",
     "x.yaml: dispersions.per_contact.ground.contact_start_sigma_s: must be a number in [0.0, 1800.0], got -5"),
    ("dispersions: {per_contact: {ground.contact_end_sigma_s: 5}}",
     "x.yaml: dispersions.per_contact.ground.contact_end_sigma_s: unknown key"),
    ("dispersions: {per_contact: [60]}", "x.yaml: dispersions.per_contact: must be a mapping"),
])
def test_bad_entries_are_one_line_errors_naming_file_and_key(extra, message):
    with pytest.raises(ScenarioError) as exc:
        parse(_with(extra), "x.yaml")
    text = str(exc.value)
    assert message in text and "\n" not in text


def test_the_loader_keeps_valid_sections_and_their_typed_plan():
    sc = parse(_with("faults: [{kind: misfire, burns: [2, 3]}, {kind: thruster_loss, start_days: 40.0}]\n"
                     "dispersions: {per_run: {chaser.mass_kg: {sigma: 0.04}}, per_firing: {thruster.level_sigma_fraction: 0.03}}"),
               "x.yaml")
    plan = F.parse_faults(sc.data["faults"], "x.yaml")
    assert plan.faults == (F.Misfire(burns=(2, 3)), F.ThrusterLoss(40.0))
    assert sc.config.extensions["faults"] == plan and sc.config["faults"] == plan   # registered section
    d = F.parse_dispersions(sc.data["dispersions"], "x.yaml")
    assert d.per_run == (("chaser.mass_kg", F.Dist("normal", 0.04)),)
    assert d.firing_sigma("thruster.level_sigma_fraction") == 0.03
    # --seed keeps them (the text is re-parsed)
    assert sc.with_overrides(seed=7).data["faults"] == sc.data["faults"]


def test_composition_and_manifest_use_the_same_dispersion_generator():
    from tools.runtime import composition

    assert composition.RNG_KEYS["dispersions"] == F.DISPERSIONS_SPAWN_KEY
    a = composition.rng_for(11, "dispersions").random(4)
    b = F.dispersion_rng(11).random(4)
    assert np.array_equal(a, b)


def _data():
    return parse(MISSION, "x.yaml").data


def test_a_keys_value_does_not_depend_on_the_other_keys():
    data = _data()
    one = F.parse_dispersions({"per_run": {"chaser.mass_kg": {"sigma": 0.04}}}, "x")
    two = F.parse_dispersions({"per_run": {"target.cd": {"sigma_fraction": 0.05}, "chaser.mass_kg": {"sigma": 0.04},
                                           "force_model.drag.ap": {"uniform": [4.0, 30.0]}}}, "x")
    a = F.draw(one, F.dispersion_rng(5), data)
    b = F.draw(two, F.dispersion_rng(5), data)
    assert a["chaser.mass_kg"] == b["chaser.mass_kg"]
    assert F.draw(two, F.dispersion_rng(5), data) == b          # seeded: the same again
    assert F.draw(two, F.dispersion_rng(6), data) != b


def test_draws_follow_the_declared_distributions():
    """Over 2000 seeds: normal mean/sigma, clipping at 3 sigma, uniform bounds (KS test), pointing cone |N|."""
    data = _data()
    d = F.parse_dispersions({"per_run": {
        "chaser.mass_kg": {"sigma": 0.04}, "chaser.drag_area_m2": {"sigma_fraction": 0.1},
        "force_model.drag.f107_f107a_sfu": {"uniform": [70.0, 250.0]}, "thruster.pointing_bias_deg": {"sigma": 1.0}}}, "x")
    rows = [F.draw(d, F.dispersion_rng(s), data) for s in range(2000)]
    m = np.array([r["chaser.mass_kg"] for r in rows])
    assert abs(m.mean() - 4.0) < 4 * 0.04 / math.sqrt(2000)
    assert 0.04 * 0.93 < m.std() < 0.04 * 1.05        # clipping at 3 sigma removes 0.3 % of the tail
    assert m.min() >= 4.0 - 3 * 0.04 - 1e-12 and m.max() <= 4.0 + 3 * 0.04 + 1e-12
    area = np.array([r["chaser.drag_area_m2"] for r in rows])
    assert abs(area.std() / 0.03 - 0.1) < 0.01
    f = np.array([r["force_model.drag.f107_f107a_sfu"] for r in rows])
    assert stats.kstest((f - 70.0) / 180.0, "uniform").pvalue > 1e-3
    cone = np.array([r["thruster.pointing_bias_deg"] for r in rows])
    assert stats.kstest(cone, stats.halfnorm(scale=1.0).cdf).pvalue > 1e-3
    clock = np.array([r[F.POINTING_CLOCK_KEY] for r in rows])
    assert stats.kstest(clock / 360.0, "uniform").pvalue > 1e-3


def test_counter_streams_are_uniform_and_order_free():
    idx = np.arange(20000)
    u = F.counter_uniform(3, F.STREAM_MISFIRE, idx)
    assert stats.kstest(u, "uniform").pvalue > 1e-3
    assert F.counter_uniform(3, F.STREAM_MISFIRE, 17) == u[17]          # asked alone: the same number
    assert not np.array_equal(u, F.counter_uniform(4, F.STREAM_MISFIRE, idx))
    assert not np.array_equal(u, F.counter_uniform(3, F.STREAM_CUT, idx))
    z = F.counter_normal(3, F.STREAM_LEVEL, idx)
    assert stats.kstest(z, "norm").pvalue > 1e-3


def test_run_plan_applies_given_faults_to_the_truth_data_only():
    sc = parse(_with("faults: [{kind: drag_area, spacecraft: chaser, drag_area_m2: 0.045},\n"
                     "  {kind: solar_activity, f107_sfu: 230.0, f107a_sfu: 220.0, ap: 20.0},\n"
                     "  {kind: gnss_outage, spacecraft: chaser, start_days: 2.0, end_days: 2.5}]"), "x.yaml")
    data = sc.data
    plan = F.run_plan(sc.config, data, 1, F.dispersion_rng(1))
    t = plan.truth_data
    # the typed config the truth receives holds the same values; the scenario's own is nominal
    c = plan.truth_config
    assert c.chaser.drag_area_m2 == 0.045 and sc.config.chaser.drag_area_m2 == 0.03
    assert (c.force_model.drag.f107_sfu, c.force_model.drag.f107a_sfu, c.force_model.drag.ap) == (230.0, 220.0, 20.0)
    assert [(o.start_days, o.end_days, o.spacecraft) for o in c.gnss.outages] == [(2.0, 2.5, "chaser")]
    assert c.extensions is sc.config.extensions and c.target == sc.config.target
    assert t["chaser"]["drag_area_m2"] == 0.045 and data["chaser"]["drag_area_m2"] == 0.03
    assert (t["force_model"]["drag"]["f107_sfu"], t["force_model"]["drag"]["f107a_sfu"], t["force_model"]["drag"]["ap"]) \
        == (230.0, 220.0, 20.0)
    assert t["gnss"]["outages"] == [{"start_days": 2.0, "end_days": 2.5, "spacecraft": "chaser"}]
    assert [e for e, _ in plan.describe()] == ["fault_planned"] * 3
    assert plan.manifest()["faults"][0]["kind"] == "drag_area"


def test_random_gnss_outages_are_a_poisson_schedule():
    f = F.GnssRandomOutages("both", per_day=2.0, duration_min=30.0)
    counts = [len(F.random_gnss_outages(f, s, 0, 50.0)) for s in range(300)]
    # a renewal process: exponential gap (mean 1/rate) then the outage: ~T / (1/rate + duration) outages
    expected = 50.0 / (1 / 2.0 + 30.0 / 1440.0)
    assert abs(np.mean(counts) - expected) < 4 * math.sqrt(expected / 300)
    o = F.random_gnss_outages(f, 1, 0, 50.0)
    assert all(b["start_days"] >= a["end_days"] for a, b in zip(o, o[1:]))


def test_attitude_drag_sets_the_charging_areas_in_the_truth_and_is_logged():
    sc = parse(_with("faults: [{kind: attitude_drag, spacecraft: chaser, charging_drag_area_m2: 0.039,\n"
                     "           firing_drag_area_m2: 0.01, charging_srp_area_m2: 0.05}]"), "x.yaml")
    plan = F.run_plan(sc.config, sc.data, 1, F.dispersion_rng(1))
    c = plan.truth_config.chaser
    assert (c.drag_area_m2, c.srp_area_m2) == (0.039, 0.05)
    assert (sc.config.chaser.drag_area_m2, sc.config.chaser.srp_area_m2) == (0.03, 0.03)  # flight's: nominal
    (ev, text), = plan.describe()
    assert ev == "fault_planned" and "firing_drag_area_m2=0.01" in text
    (m,) = plan.manifest()["faults"]
    assert m["kind"] == "attitude_drag" and m["firing_drag_area_m2"] == 0.01 and m["firing_srp_area_m2"] is None


def test_contact_shifts_are_per_contact_counter_draws_of_the_declared_normal():
    """Seeded by (seed, contact index) only; N(0, sigma) clipped at 3 sigma (KS test inside the clip)."""
    idx = np.arange(20000)
    s = F.contact_shift_s(3, idx, 60.0)
    assert F.contact_shift_s(3, 17, 60.0) == s[17] and np.array_equal(F.contact_shift_s(3, idx[::-1], 60.0), s[::-1])
    assert np.array_equal(F.contact_shift_s(3, idx, 60.0), s)
    assert not np.array_equal(F.contact_shift_s(4, idx, 60.0), s)
    assert np.abs(s).max() <= 180.0
    assert abs(s.mean()) < 4 * 60.0 / math.sqrt(idx.size)
    inside = s[np.abs(s) < 180.0] / 60.0
    assert stats.kstest(inside, stats.truncnorm(-3, 3).cdf).pvalue > 1e-3
    assert abs(np.mean(np.abs(s) >= 180.0) - 2 * stats.norm.sf(3)) < 0.002   # the clipped tail: 0.27 %
    # its own stream: independent of the other per-contact draws (missed contacts)
    assert abs(np.corrcoef(s, F.counter_uniform(3, F.STREAM_CONTACT, idx))[0, 1]) < 0.03
    d = F.parse_dispersions({"per_contact": {"ground.contact_start_sigma_s": 60.0}}, "x")
    assert d.contact_sigma("ground.contact_start_sigma_s") == 60.0 and bool(d)


def test_uplink_delays_are_seeded_per_frame_with_the_declared_probability_and_range():
    f = F.UplinkErrors(delay_probability=0.3, delay_max_s=5000.0)
    d = [F.uplink_delay_s(2, k, f) for k in range(20000)]
    late = np.array([x for x in d if x is not None])
    assert abs(late.size / 20000 - 0.3) < 4 * math.sqrt(0.3 * 0.7 / 20000)
    assert late.min() > 0.0 and late.max() <= 5000.0
    assert stats.kstest(late / 5000.0, "uniform").pvalue > 1e-3
    assert [F.uplink_delay_s(2, k, f) for k in (9, 3)] == [d[9], d[3]]
    assert F.uplink_delay_s(2, 1, F.UplinkErrors(drop_probability=0.5)) is None


def test_counter_streams_of_every_draw_are_distinct_with_many_faults():
    """No two kinds of draw share a raw counter stream, even with 200 faults in one run: a
    shared stream would correlate, e.g., GNSS outliers with uplink corruption (a seventh fault
    in a profile once reached the uplink streams 70..72)."""
    n = 200

    def normal(s):
        return [1000 + 2 * s, 1001 + 2 * s]

    raw = [F.STREAM_MISFIRE, F.STREAM_CUT, F.STREAM_CONTACT, F.STREAM_UPLINK_BIT,
           F.STREAM_UPLINK_DELAY, F.STREAM_UPLINK_DELAY + 1]
    raw += [F.STREAM_UPLINK * 10 + j for j in range(3)]          # ground/component.py uplink corruption
    raw += [F.STREAM_GNSS_OUTAGE + k for k in range(n)]
    for s in (F.STREAM_LEVEL, F.STREAM_POINT_CONE, F.STREAM_POINT_CLOCK, F.STREAM_CONTACT_SHIFT):
        raw += normal(s)
    for k in range(n):
        for sc in (0, 1):
            base = F.outlier_stream(k, sc)
            raw.append(base)
            for j in (1, 2, 3):
                raw += normal(base + j)
    assert len(raw) == len(set(raw))
    # the first six outlier faults keep the streams seeded runs were drawn with
    assert [F.outlier_stream(k, 1) for k in range(6)] == [F.STREAM_OUTLIER + 10 * k + 3 for k in range(6)]
