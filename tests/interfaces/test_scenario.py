"""Scenario loading: one typed, frozen config; every key checked once, one clear line naming
file and key; inheritance (base:); hostile input (duplicate keys, encodings, depth, size)."""
import dataclasses
import pathlib
import subprocess
import sys
import time

import pytest

from interfaces import scenario as sc
from interfaces import scenario_config as scc
from interfaces.uplink_frame import KEY_ID_LEN

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
DEFAULT = (SCENARIOS / "ep_gemini.yaml").read_text()
CASE = (SCENARIOS / "validation_full.yaml").read_text()


def error_of(text: str, kind: str | None = None, path: str = "bad.yaml") -> str:
    with pytest.raises(sc.ScenarioError) as err:
        sc.parse(text, path, kind)
    msg = str(err.value)
    assert msg.startswith(f"{path}: ") and "\n" not in msg, msg
    return msg


@pytest.mark.parametrize("name", ["ep_gemini", "ep_gemini_stations", "short_setup", "validation_full",
                                  "validation_j2"])
def test_shipped_scenarios_load(name):
    s = sc.load(SCENARIOS / f"{name}.yaml")
    assert s.epoch_ns == 1717200000000000000  # 2024-06-01T00:00:00Z, the paper's mission epoch


def test_default_scenario_holds_the_corrected_paper_values():
    c = sc.load(SCENARIOS / "ep_gemini.yaml").config
    th = c.chaser.thruster
    assert th.thrust_n == pytest.approx(6e-3)  # 6 mN, not 6 uN
    assert th.total_impulse_n_s / c.chaser.mass_kg == pytest.approx(67.5)  # paper: dV_max = 67.5 m/s
    assert c.target.initial_elements.e == pytest.approx(0.0019)
    assert c.flight.desired.delta_e == pytest.approx(0.001)
    assert c.flight.desired.delta_i_deg == pytest.approx(0.02)
    assert th.max_firing_s == 900.0


# ---------------------------------------------------------------------- the typed config
def test_config_is_frozen_typed_and_readable_as_a_mapping():
    c = sc.parse(DEFAULT).config
    assert isinstance(c, scc.MissionConfig)
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.chaser.thruster.thrust_n = 0.6
    assert isinstance(c.gnss.outages, tuple) and isinstance(c.ground.contacts.stations[0], scc.Station)
    assert isinstance(c.force_model.gravity, scc.Egm96Gravity)
    # the mapping view flight code reads: same values, absent optional keys behave as on a dict
    assert c["chaser"]["thruster"]["thrust_n"] == c.chaser.thruster.thrust_n
    up = c["ground"]["uplink"]
    assert up.get("key_file") is None and "key_file" not in up and up.get("max_age_s", 5.0) == 5.0
    assert up.get("window", 1) == 64
    assert dict(c.flight.guidance)["e_cor_mode"] == "pair"
    hash(c)  # frozen all the way down


def test_guidance_section_holds_only_the_keys_given():
    text = DEFAULT.replace("    raan_phase_days: 30.0 ", "    raan_phase_days: 12.0 ", 1)
    text = text[: text.index("  guidance:")] + "  guidance: {raan_phase_days: 12.0, min_burn_s: 3}\n"
    g = sc.parse(text).config.flight.guidance
    assert dict(g) == {"raan_phase_days": 12.0, "min_burn_s": 3}
    defaults = {"raan_phase_days": 30.0, "telemetry_interval_s": 1800.0}
    assert {**defaults, **g} == {"raan_phase_days": 12.0, "telemetry_interval_s": 1800.0, "min_burn_s": 3}
    no_guidance = DEFAULT[: DEFAULT.index("  guidance:")]
    assert sc.parse(no_guidance).config.flight.get("guidance") is None


def test_the_propagator_models_are_exactly_what_the_config_admits():
    """One validator: values the sim cannot fly are refused at load (they used to pass here)."""
    assert "srp.shadow: must be one of conical, got 'cylindrical'" in error_of(
        DEFAULT.replace("shadow: conical", "shadow: cylindrical"))
    assert "force_model.gravity.model: must be one of egm96, j2, got 'point_mass'" in error_of(
        DEFAULT.replace("model: egm96", "model: point_mass"))
    j2 = (SCENARIOS / "validation_j2.yaml").read_text()
    assert isinstance(sc.parse(j2).config.force_model.gravity, scc.J2Gravity)
    assert "force_model.gravity.degree: unknown key" in error_of(j2.replace("axis: gcrf_z", "axis: gcrf_z, degree: 4"))
    assert "force_model.gravity.re_m: missing" in error_of(j2.replace(", re_m: 6378136.3", ""))
    assert "force_model.gravity.mu_m3_s2: unknown key" in error_of(
        DEFAULT.replace("{model: egm96, degree: 20, order: 20}", "{model: egm96, degree: 20, order: 20, mu_m3_s2: 1.0}"))


# ---------------------------------------------------------------------- one line per bad value
@pytest.mark.parametrize("old,new,expect", [
    ("thrust_n: 0.006", "thrust_n: -0.006", "chaser.thruster.thrust_n: must be > 0"),
    ("thrust_n: 0.006", "thrust_n: true", "chaser.thruster.thrust_n: must be a number, got True"),
    ("isp_s: 100.0", "isp_sec: 100.0", "chaser.thruster.isp_sec: unknown key"),
    ("mode: cadence", "mode: sometimes", "ground.contacts.mode: must be one of"),
    ("seed: 1", "seed: one", "scenario.seed: must be an integer"),
    ("seed: 1", "seed: -1", "scenario.seed: must be >= 0"),
    ("seed: 1", "seed: true", "scenario.seed: must be an integer, got True"),
    ("e: 0.0019", "e: 1.5", "target.initial_elements.e: must be < 0.1"),
    ("e: 0.0019", "e: 0.5", "target.initial_elements.e: must be < 0.1, got 0.5"),
    ("a_km: 6925.68", "a_km: 6400.0", "target.initial_elements.a_km: perigee altitude"),
    ("delta_e: 0.00043", "delta_e: 0.099", "chaser.separation.delta_e: gives the chaser e"),
    ("rate_s: 60.0", "rate_s: 1.0e+14", "gnss.rate_s: must be <= 86400"),
    ("rate_s: 60.0", "rate_s: 1e14", "YAML reads 1e14 as text"),
    ("epoch_utc: \"2024-06-01T00:00:00Z\"", "epoch_utc: \"June first\"", "scenario.epoch_utc: must be an ISO-8601"),
    ("epoch_utc: \"2024-06-01T00:00:00Z\"", "epoch_utc: \"1900-01-01T00:00:00Z\"",
     "scenario.epoch_utc: must be inside the time-scale tables, 1960-01-01"),
    ("epoch_utc: \"2024-06-01T00:00:00Z\"", "epoch_utc: \"9999-12-31T00:00:00Z\"",
     "scenario.epoch_utc: must be inside the time-scale tables"),
    ("epoch_utc: \"2024-06-01T00:00:00Z\"", "epoch_utc: \"2028-12-01T00:00:00Z\"",
     "scenario.duration_days: the run must end inside the time-scale tables"),
    ("epoch_utc: \"2024-06-01T00:00:00Z\"", "epoch_utc: \"2024-06-01T00:00:00\"", "has no time zone"),
    ("duration_days: 101.0", "duration_days: 1.0e-9", "scenario.duration_days: must be >= 0.001"),
    ("duration_days: 101.0", "duration_days: 36500.0", "scenario.duration_days: must be <= 1096"),
    ("duration_days: 101.0", "duration_days: .nan", "scenario.duration_days: must be finite"),
    ("commissioning_days: 30.0", "commissioning_days: 1.0e+300", "flight.commissioning_days: must be <= 1096"),
    ("commissioning_days: 30.0", "commissioning_days: .inf", "flight.commissioning_days: must be finite"),
    ("key_id: ground-key-1", "key_id: " + "k" * 36, "ground.uplink.key_id: must be 1..16 printable ASCII"),
    ("key_id: ground-key-1", "key_id: schlüssel", "ground.uplink.key_id: must be 1..16 printable ASCII"),
    ("key_id: ground-key-1", "key_id: \"a\\0b\"", "ground.uplink.key_id: must be printable"),
    ("key_env: EPG_UPLINK_KEY ", "key_env: 1-BAD ", "ground.uplink.key_env: must be an environment variable name"),
    ("window: 64 ", "window: 0 ", "ground.uplink.window: must be >= 1"),
    ("min_soc: 0.3", "min_soc: 1.0", "chaser.battery.min_soc: must be below initial_soc"),
    ("total_impulse_n_s: 270.0", "total_impulse_n_s: 27000.0", "chaser.thruster.total_impulse_n_s: needs 27.53 kg"),
    ("jitter_min: 20.0", "jitter_min: 90.0", "ground.contacts.jitter_min: 2 x jitter_min + duration_min"),
    ("name: ep_gemini", "name: ../../x", "scenario.name: must be a name"),
    ("name: ep_gemini", "name: a..b", "scenario.name: must be a name, not a path"),
    ("order: 20}", "order: 30}", "force_model.gravity.order: must be <= degree (20)"),
    ("e_cor_mode: pair", "e_cor_mode: both", "flight.guidance.e_cor_mode: must be one of pair, paper"),
    ("min_burn_s: 2", "min_burn_s: 2.5", "flight.guidance.min_burn_s: must be an integer"),
    ("    fix_raan_in_i_cor: true", "    fix_raan: true", "flight.guidance.fix_raan: unknown key"),
    ("outages: []", "outages: {}", "gnss.outages: must be a list"),
    ("outages: []", "outages: [{start_days: \"a\", end_days: 2.0, spacecraft: both}]",
     "gnss.outages[0].start_days: must be a number, got 'a'"),
    ("outages: []", "outages: [{start_days: 1.0, end_days: 2.0, spacecraft: both}, 7]",
     "gnss.outages[1]: must be a mapping, got 7"),
    ("outages: []", "outages: [{start_days: 1.0, end_days: 2.0}]", "gnss.outages[0].spacecraft: missing"),
    ("outages: []", "outages: [{start_days: 3.0, end_days: 2.0, spacecraft: both}]",
     "gnss.outages[0].end_days: must be > start_days"),
    ("outages: []", "outages: [{start_days: 1.0, end_days: 2.0, spacecraft: moon}]",
     "gnss.outages[0].spacecraft: must be one of target, chaser, both"),
    ("lat_deg: 22.99", "lat_deg: north", "ground.contacts.stations[0].lat_deg: must be a number, got 'north'"),
    ("lat_deg: 22.99", "lat_deg: 95.0", "ground.contacts.stations[0].lat_deg: must be <= 90"),
    ("min_elevation_deg: 10.0", "min_elevation_deg: 90.0", "stations[0].min_elevation_deg: must be < 90"),
    ("{name: tainan,", "{name: ../tainan,", "ground.contacts.stations[0].name: must be a name"),
    ("{name: tainan,", "{nom: tainan,", "ground.contacts.stations[0].nom: unknown key"),
    ("third_body: {sun: true", "third_body: {sun: yes please", "force_model.third_body.sun: must be true or false"),
    ("truth_log:", "truth_logs:", "truth_logs: unknown key"),
])
def test_bad_values_give_one_line_naming_file_and_key(old, new, expect):
    assert old in DEFAULT, old
    assert expect in error_of(DEFAULT.replace(old, new, 1))


def test_a_yaml_timestamp_epoch_is_the_same_epoch():
    unquoted = sc.parse(DEFAULT.replace('epoch_utc: "2024-06-01T00:00:00Z"', "epoch_utc: 2024-06-01T00:00:00Z"))
    assert unquoted.config == sc.parse(DEFAULT).config


@pytest.mark.parametrize("old,new,expect", [
    ("r_gcrf_m: [6903009.9152534, 362496.2909645, 0.0]", "r_gcrf_m: [6903009.9, 362496.3]",
     "spacecraft.r_gcrf_m: must be a list of 3 finite numbers"),
    ("r_gcrf_m: [6903009.9152534, 362496.2909645, 0.0]", "r_gcrf_m: [1.0, 2.0, 3.0]", "spacecraft.r_gcrf_m: |r| must be"),
    ("r_gcrf_m: [6903009.9152534, 362496.2909645, 0.0]", "r_gcrf_m: [6903009.9, .nan, 0.0]",
     "spacecraft.r_gcrf_m: must be a list of 3 finite numbers"),
    ("step_s: 60.0", "step_s: 0.0", "output.step_s: must be >= 1"),
    ("ap_mode: three_hourly", "ap_mode: x", "force_model.drag.ap_mode: must be one of"),
    ("f107_sfu: 150.0", "f107_sfu: -1.0", "force_model.drag.f107_sfu: must be >= 0"),
    ("rtol: 1.0e-12", "rtol: 0.5", "integrator.rtol: must be <= 1e-06"),
    ("  atol_m: 1.0e-4\n", "", "integrator.atol_m: missing"),
    ("third_body: {sun: true, moon: true}", "third_body: {sun: true, moon: true}\n  tides: true",
     "force_model.tides: unknown key"),
])
def test_bad_case_values_name_their_key(old, new, expect):
    assert old in CASE, old
    assert expect in error_of(CASE.replace(old, new, 1))


def test_a_mission_is_not_a_case():
    assert "this is a mission scenario" in error_of(DEFAULT, kind="case")
    assert "this is a single-spacecraft propagation case" in error_of(CASE, kind="mission")


# ---------------------------------------------------------------------- hostile text
def test_a_key_given_twice_is_an_error_not_the_last_one_winning():
    text = DEFAULT.replace("thrust_n: 0.006", "thrust_n: 0.006\n    thrust_n: 600.0", 1)
    msg = error_of(text)
    assert "chaser.thruster.thrust_n: duplicate key (lines 30 and 31)" in msg
    assert "scenario: duplicate key" in error_of(DEFAULT + "\nscenario: {name: x}\n")
    assert "gnss.outages[0].end_days: duplicate key" in error_of(
        DEFAULT.replace("outages: []", "outages: [{start_days: 1.0, end_days: 2.0, end_days: 3.0, spacecraft: both}]"))


@pytest.mark.parametrize("text,expect", [
    ("[" * 50_000 + "]" * 50_000, "nested deeper than 20 levels"),
    ("a:\n" + "".join(" " * (k + 1) + "a:\n" for k in range(200)), "nested deeper than 20 levels"),
    ("- 1\n- 2\n", "must be a YAML mapping"),
    ("", "must be a YAML mapping"),
    ("scenario: [\n", "not valid YAML (line 2)"),
    ("scenario: \x00\n", "not valid YAML"),
    ("scenario: !!python/object:os.system {}\n", "not valid YAML"),
    ("scenario: 2024-13-45\n", "not valid YAML"),          # a timestamp that is no date
    ("seed: " + "9" * 5000 + "\n", "not valid YAML"),      # beyond Python's int-string limit
    ("1: x\n", "1: unknown key"),
    ("[a]: x\n", "not valid YAML"),
    ("# x\n" * 300_000, "larger than 1024 KiB"),
])
def test_hostile_text_gives_one_line(text, expect):
    assert expect in error_of(text)


def test_shared_aliases_are_neither_expanded_nor_a_hang():
    lol = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lol += [f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * 10) + "]" for k in range(1, 9)]
    t0 = time.perf_counter()
    assert "a0: unknown key" in error_of("\n".join(lol) + "\n")
    bomb = "\n".join(["x: &x [" + ", ".join(["{start_days: 1.0}"] * 10) + "]",
                      "y: &y [" + ", ".join(["*x"] * 10) + "]"])
    assert "unknown key" in error_of(bomb)
    assert time.perf_counter() - t0 < 2.0


def test_file_limits(tmp_path):
    p = tmp_path / "latin1.yaml"
    p.write_bytes(DEFAULT.replace("Lin, Kong", "Lin, K\xf6ng").encode("latin-1"))
    with pytest.raises(sc.ScenarioError, match=r"latin1.yaml: not UTF-8 text \(byte \d+\)$"):
        sc.load(p)
    big = tmp_path / "big.yaml"
    big.write_text(DEFAULT + "#" * (1 << 20))
    with pytest.raises(sc.ScenarioError, match="big.yaml: larger than 1024 KiB"):
        sc.load(big)
    with pytest.raises(sc.ScenarioError, match="is a directory"):
        sc.load(tmp_path)
    with pytest.raises(sc.ScenarioError, match="no such scenario file"):
        sc.load(tmp_path / "nope.yaml")


def test_a_long_list_is_refused_quickly():
    entry = "    - {start_days: 1.0, end_days: 2.0, spacecraft: both}\n"
    n = (sc.MAX_BYTES - len(DEFAULT)) // len(entry) - 10  # just under the size limit: ~18,000 entries
    text = DEFAULT.replace("  outages: []", "  outages:\n" + entry * n)
    t0 = time.perf_counter()
    assert f"gnss.outages: must have at most {scc.MAX_LIST} entries" in error_of(text)
    assert time.perf_counter() - t0 < 1.0  # refused on the event stream, before ~18,000 entries are built
    many = "\n".join(f"k{j}: 1" for j in range(sc.MAX_NODES + 1))
    assert "top level: more than 1000 keys" in error_of(many)
    flat = "x: [" + ", ".join(["[1, 2, 3, 4, 5, 6, 7, 8, 9]"] * 2500) + "]"
    assert "x: must have at most 1000 entries" in error_of(flat)
    wide = "x: [" + ", ".join(["[" + ", ".join(["1"] * 999) + "]"] * 21) + "]"
    assert f"more than {sc.MAX_NODES} values" in error_of(wide)


def test_key_file_must_exist_and_be_a_file(tmp_path):
    def with_key_file(path):
        f = tmp_path / "s.yaml"
        f.write_text(DEFAULT.replace("    key_id: ground-key-1", f"    key_id: ground-key-1\n    key_file: {path}"))
        return f
    with pytest.raises(sc.ScenarioError, match=r"ground.uplink.key_file: no such file: .*missing.key$"):
        sc.load(with_key_file(tmp_path / "missing.key"))
    with pytest.raises(sc.ScenarioError, match="ground.uplink.key_file: is a directory"):
        sc.load(with_key_file(tmp_path))
    good = tmp_path / "k.key"
    good.write_text("00" * 32)
    assert sc.load(with_key_file(good)).config.ground.uplink.key_file == str(good)


# ---------------------------------------------------------------------- names and paths
def test_names_are_names_and_paths_are_paths(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert sc.resolve("short_setup") == SCENARIOS / "short_setup.yaml"
    assert sc.resolve("short_setup.yaml") == SCENARIOS / "short_setup.yaml"  # bare NAME.yaml: shipped fallback
    # a name never reaches outside scenarios/ (this one used to load scenarios/../scenarios/ep_gemini.yaml)
    for bad in ("../scenarios/ep_gemini", "../x", "..", "a b", "-x", "ep_gemini/", "/dev/zero"):
        with pytest.raises(sc.ScenarioError) as err:
            sc.resolve(bad)
        assert "\n" not in str(err.value)
    own = tmp_path / "mine.yaml"
    own.write_text(DEFAULT)
    assert sc.resolve("mine.yaml") == own.relative_to(tmp_path) or sc.resolve("mine.yaml").resolve() == own
    assert sc.resolve(str(own)) == own


# ---------------------------------------------------------------------- inheritance
def test_override_files_resolve_to_the_default_with_exactly_their_changes():
    """short_setup and ep_gemini_stations were full copies; as override files they must give
    exactly the default scenario with the changes their comments state (checked against the
    former full copies when they were shrunk)."""
    base = sc.load(SCENARIOS / "ep_gemini.yaml").config
    short = sc.load(SCENARIOS / "short_setup.yaml").config
    r = dataclasses.replace
    want = r(base,
             scenario=r(base.scenario, name="short_setup", duration_days=3.0),
             chaser=r(base.chaser, separation=scc.Separation(delta_a_km=0.0, delta_e=0.0)),
             force_model=r(base.force_model, gravity=scc.Egm96Gravity(model="egm96", degree=8, order=8)),
             flight=r(base.flight, commissioning_days=0.3, keeping=None))
    assert short == want
    stations = sc.load(SCENARIOS / "ep_gemini_stations.yaml").config
    want = r(base, scenario=r(base.scenario, name="ep_gemini_stations"),
             ground=r(base.ground, contacts=r(base.ground.contacts, mode="stations")),
             flight=r(base.flight, stale_data_limit_min=1000.0))
    assert stations == want


def test_resolved_text_reproduces_the_config():
    """The manifest stores Scenario.text; replay parses it alone (no base file at hand)."""
    for name in ("short_setup", "ep_gemini_stations"):
        s = sc.load(SCENARIOS / f"{name}.yaml")
        assert "base:" not in s.text and s.text.startswith("# resolved scenario: ")
        again = sc.parse(s.text, "<manifest>")
        assert again.config == s.config and again.text == s.text
    plain = sc.load(SCENARIOS / "ep_gemini.yaml")
    assert plain.text == DEFAULT  # no base, no override: the file as written, comments and all


def test_merge_is_deep_for_mappings_and_replaces_lists():
    assert sc.merge({"a": {"b": 1, "c": [1, 2]}, "d": 1}, {"a": {"c": [3]}, "e": 2}) == \
        {"a": {"b": 1, "c": [3]}, "d": 1, "e": 2}
    assert sc.merge({"a": {"b": 1}}, {"a": None}) == {"a": None}


def test_base_chain_override_and_errors(tmp_path):
    (tmp_path / "mid.yaml").write_text("base: ep_gemini\nscenario: {name: mid, seed: 5}\n")
    (tmp_path / "top.yaml").write_text("base: mid\nscenario: {name: top}\nforce_model: {drag: null}\n"
                                       "gnss: {outages: [{start_days: 1.0, end_days: 2.0, spacecraft: chaser}]}\n")
    top = sc.load(tmp_path / "top.yaml")
    assert top.config.scenario.seed == 5 and top.name == "top" and top.config.force_model.drag is None
    assert top.config.gnss.outages == (scc.Outage(start_days=1.0, end_days=2.0, spacecraft="chaser"),)
    assert "base mid <- ep_gemini" in top.text.splitlines()[0]
    assert sc.parse(top.text).config == top.config
    (tmp_path / "a.yaml").write_text("base: b\n")
    (tmp_path / "b.yaml").write_text("base: a\n")
    with pytest.raises(sc.ScenarioError, match="inherits from itself"):
        sc.load(tmp_path / "a.yaml")
    for bad, expect in (("../ep_gemini", "base: must be the name of a scenario"), ("nowhere", "no scenario named"),
                        ("[1]", "base: must be the name")):
        (tmp_path / "x.yaml").write_text(f"base: {bad}\n")
        with pytest.raises(sc.ScenarioError, match=expect):
            sc.load(tmp_path / "x.yaml")
    (tmp_path / "y.yaml").write_text("base: ep_gemini\nchaser: {thruster: {thrust_n: 0.0}}\n")
    with pytest.raises(sc.ScenarioError, match=r"y.yaml: chaser.thruster.thrust_n: must be > 0, got 0$"):
        sc.load(tmp_path / "y.yaml")


# ---------------------------------------------------------------------- command-line overrides
def test_days_and_seed_overrides_are_named_and_kept_in_the_text():
    s = sc.load(SCENARIOS / "ep_gemini.yaml").with_overrides(days=3.0, seed=7)
    assert s.config.scenario.duration_days == 3.0 and s.seed == 7
    assert sc.parse(s.text).config == s.config and "--days 3.0, --seed 7" in s.text.splitlines()[0]
    base = sc.load(SCENARIOS / "ep_gemini.yaml")
    for kw, expect in ((dict(days=1e-9), "--days: must be 0.001 .. 1096 days, got 1e-09"),
                       (dict(days=float("nan")), "--days: must be a finite number"),
                       (dict(days=1e9), "--days: must be 0.001 .. 1096 days"),
                       (dict(seed=-1), "--seed: must be an integer")):
        with pytest.raises(sc.ScenarioError) as err:
            base.with_overrides(**kw)
        assert str(err.value).startswith(expect)
    short = sc.load(SCENARIOS / "short_setup.yaml").with_overrides(days=1.0)
    assert short.text.splitlines()[0] == "# resolved scenario: " + str(SCENARIOS / "short_setup.yaml") + \
        ", base ep_gemini, --days 1.0"
    assert sc.parse(short.text).config == short.config and short.config.scenario.duration_days == 1.0
    late = sc.parse(DEFAULT.replace("2024-06-01T00:00:00Z", "2028-06-01T00:00:00Z"))
    with pytest.raises(sc.ScenarioError, match="^--days: the run must end inside the time-scale tables"):
        late.with_overrides(days=300.0)


def test_cli_exits_2_with_one_line_and_no_traceback(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(DEFAULT.replace("cd: 2.2", "cd: fast", 1))
    p = subprocess.run([sys.executable, "-m", "tools.cli", "run", str(bad), "--in-process"], capture_output=True,
                       text=True, cwd=tmp_path, timeout=60)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and str(bad) in lines[0] and "target.cd" in lines[0]


def test_load_time_of_the_typed_scenario():
    sc.load(SCENARIOS / "short_setup.yaml")  # imports and the time-table probe done once
    t0 = time.perf_counter()
    for _ in range(20):
        sc.load(SCENARIOS / "short_setup.yaml")
    per_load_ms = (time.perf_counter() - t0) / 20 * 1e3
    print(f"typed scenario load (with base): {per_load_ms:.2f} ms")
    # measured ~3.5 ms idle, ~60 ms at load 15 on 2 cores: this guards against a pathological
    # loader (seconds), not a benchmark (speed figures come from `epg bench`)
    assert per_load_ms < 1000.0


def test_key_id_bound_is_the_frame_field():
    assert KEY_ID_LEN == 16
    ok = DEFAULT.replace("key_id: ground-key-1", "key_id: " + "k" * KEY_ID_LEN)
    assert sc.parse(ok).config.ground.uplink.key_id == "k" * KEY_ID_LEN
    assert "key_id" in error_of(DEFAULT.replace("key_id: ground-key-1", "key_id: " + "k" * (KEY_ID_LEN + 1)))


def test_extension_sections_plug_in(monkeypatch):
    def faults(raw, key):
        if not isinstance(raw, list):
            raise scc.Invalid(key, "must be a list")
        return tuple(raw)
    monkeypatch.setitem(sc.SECTIONS, "mission", {"faults": faults})
    c = sc.parse(DEFAULT + "faults: [1, 2]\n").config
    assert c.extensions["faults"] == (1, 2) and c["faults"] == (1, 2)
    assert "faults: must be a list" in error_of(DEFAULT + "faults: 3\n")
    assert "faults" not in sc.parse(DEFAULT).config.extensions
