"""Scenario files: load a YAML scenario and validate every key and value.

A scenario is the single place for every number of a run (the paper's values, the model
settings, the seeds). Loading checks each key against the schema below: an unknown key,
a wrong type or an impossible value raises :class:`ScenarioError` whose text is one line
naming the file and the key, e.g.
``scenarios/x.yaml: chaser.thruster.thrust_n: must be > 0, got -0.006``.
Units follow the key names (km, deg, days, min only where the key says so).
"""
from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Any, Callable

import yaml

from interfaces import faults as _faults
from interfaces.timeutil import NS_PER_DAY, iso_to_ns


class ScenarioError(ValueError):
    """One-line, user-facing scenario problem."""


@dataclasses.dataclass(frozen=True)
class Leaf:
    kind: str  # number | int | bool | str | list | time | enum | vec3
    check: Callable[[Any], str | None] | None = None
    choices: tuple = ()
    optional: bool = False


def num(lo=None, hi=None, lo_open=False, hi_open=False, optional=False) -> Leaf:
    def check(x):
        if not math.isfinite(x):
            return f"must be finite, got {x}"
        if lo is not None and (x <= lo if lo_open else x < lo):
            return f"must be {'>' if lo_open else '>='} {lo}, got {x}"
        if hi is not None and (x >= hi if hi_open else x > hi):
            return f"must be {'<' if hi_open else '<='} {hi}, got {x}"
        return None
    return Leaf("number", check, optional=optional)


def integer(lo=None, hi=None) -> Leaf:
    def check(x):
        if lo is not None and x < lo:
            return f"must be >= {lo}, got {x}"
        if hi is not None and x > hi:
            return f"must be <= {hi}, got {x}"
        return None
    return Leaf("int", check)


def enum(*choices) -> Leaf:
    return Leaf("enum", choices=choices)


BOOL = Leaf("bool")
STR = Leaf("str")
TIME = Leaf("time")
VEC3 = Leaf("vec3")
POS = num(0.0, lo_open=True)
NONNEG = num(0.0)
FRACTION = num(0.0, 1.0)

SPACECRAFT_BODY = {
    "mass_kg": POS, "drag_area_m2": NONNEG, "cd": NONNEG, "srp_area_m2": NONNEG, "cr": num(0.0, 2.0),
}

FORCE_MODEL = {
    "gravity": {
        "model": enum("egm96", "j2", "point_mass"),
        "degree": integer(2, 36), "order": integer(0, 36),
        "mu_m3_s2": POS, "j2": num(), "re_m": POS, "axis": enum("gcrf_z"),
    },
    "drag?": {
        "model": enum("nrlmsise00"),
        "f107_sfu": num(0.0, 400.0), "f107a_sfu": num(0.0, 400.0), "ap": num(0.0, 400.0),
        "ap_mode": enum("three_hourly", "daily"),
    },
    "srp?": {"p_1au_n_m2": NONNEG, "shadow": enum("conical", "cylindrical", "none")},
    "third_body": {"sun": BOOL, "moon": BOOL},
}

INTEGRATOR = {"rtol": num(1e-15, 1e-6), "atol_m": num(0.0, 10.0, lo_open=True)}

ELEMENTS = {
    "a_km": num(6378.137, lo_open=True), "e": num(0.0, 1.0, hi_open=True), "i_deg": num(0.0, 180.0),
    "raan_deg": num(-360.0, 360.0), "argp_deg": num(-360.0, 360.0), "nu_deg": num(-360.0, 360.0),
}

MISSION_SCHEMA = {
    "scenario": {"name": STR, "epoch_utc": TIME, "duration_days": num(0.0, 3650.0, lo_open=True),
                 "seed": integer(0)},
    "target": {"initial_elements": ELEMENTS, **SPACECRAFT_BODY},
    "chaser": {
        "separation": {"delta_a_km": num(-100.0, 100.0), "delta_e": num(-0.1, 0.1)},
        **SPACECRAFT_BODY,
        "thruster": {"thrust_n": POS, "isp_s": POS, "power_w": NONNEG, "total_impulse_n_s": POS,
                     "max_firing_s": POS},
        "battery": {"capacity_wh": POS, "initial_soc": FRACTION, "min_soc": FRACTION, "bus_load_w": NONNEG,
                    "solar_power_sun_pointing_w": NONNEG, "solar_power_firing_w": NONNEG},
    },
    "force_model": FORCE_MODEL,
    "integrator": INTEGRATOR,
    "gnss": {"rate_s": num(1.0, 86400.0), "sigma_pos_m": NONNEG, "sigma_vel_m_s": NONNEG,
             "outages": Leaf("list")},
    "truth_log": {"rate_s": num(1.0, 86400.0)},
    "ground": {
        "contacts": {"mode": enum("cadence", "stations"), "mean_interval_min": POS, "jitter_min": NONNEG,
                     "duration_min": POS, "stations": Leaf("list")},
        "processing_latency_s": NONNEG,
        "uplink": {"key_env": STR, "key_id": STR, "key_file?": STR, "window": integer(1),
                   "max_age_s?": POS},
    },
    "flight": {
        "commissioning_days": NONNEG, "circumnavigation_days": NONNEG,
        "desired": {"delta_a_km": num(), "delta_e": num(0.0, 0.1), "delta_i_deg": num(-10.0, 10.0),
                    "delta_raan_deg": num(), "delta_u_deg": num(), "e_direction_deg": num(-360.0, 360.0),
                    "cancel_j2_drift": Leaf("bool", optional=True)},
        "approach_distance_km": POS, "charging_orbits": num(0.0), "stale_data_limit_min": POS,
        "guidance?": {   # flight/controller.py GUIDANCE_DEFAULTS: every key may be left out
            "raan_phase_days": num(0.0, lo_open=True, optional=True),
            "max_hold_offset_km": num(0.0, lo_open=True, optional=True),
            "approach_reserve_km": num(0.0, lo_open=True, optional=True),
            "approach_days": num(0.0, lo_open=True, optional=True),
            "centring_days": num(0.0, lo_open=True, optional=True),
            "setup_lead_days": num(0.0, optional=True), "setup_days": num(0.0, lo_open=True, optional=True),
            "e_cor_mode": Leaf("enum", choices=("pair", "paper"), optional=True),
            "double_duty": Leaf("bool", optional=True), "fix_raan_in_i_cor": Leaf("bool", optional=True),
            "min_burn_s": Leaf("int", integer(1, 900).check, optional=True),
            "da_tol_m": num(0.0, lo_open=True, optional=True), "i_tol_deg": num(0.0, lo_open=True, optional=True),
            "e_tol": num(0.0, lo_open=True, optional=True), "centre_tol_km": num(0.0, lo_open=True, optional=True),
            "planning_lead_s": num(0.0, 3600.0, optional=True),
            "telemetry_interval_s": num(60.0, 86400.0, optional=True),
        },
    },
}

CASE_SCHEMA = {
    "case": {"name": STR, "epoch_utc": TIME},
    "spacecraft": {"r_gcrf_m": VEC3, "v_gcrf_m_s": VEC3, **SPACECRAFT_BODY},
    "force_model": FORCE_MODEL,
    "integrator": INTEGRATOR,
    "output": {"step_s": num(1.0, 86400.0)},
}

#: Keys that may be left out (dotted paths into the schema; "key?" in a schema marks a
#: section that may be null or absent; leaves marked optional likewise).
OPTIONAL = {
    "force_model.gravity.degree", "force_model.gravity.order", "force_model.gravity.mu_m3_s2",
    "force_model.gravity.j2", "force_model.gravity.re_m", "force_model.gravity.axis",
    "ground.uplink.window", "gnss.outages", "ground.contacts.stations", "ground.contacts.jitter_min",
}


def _check(schema: dict, data: Any, path: str, errors: list[str]) -> None:
    if not isinstance(data, dict):
        errors.append(f"{path or 'top level'}: must be a mapping, got {type(data).__name__}")
        return
    keys = {k.rstrip("?"): k for k in schema}
    for key in data:
        if key not in keys:
            where = f"{path}." if path else ""
            errors.append(f"{where}{key}: unknown key (known here: {', '.join(sorted(keys))})")
            return
    for name, raw in keys.items():
        sub = schema[raw]
        dotted = f"{path}.{name}" if path else name
        if name not in data:
            if raw.endswith("?") or dotted in OPTIONAL or (isinstance(sub, Leaf) and sub.optional):
                continue
            errors.append(f"{dotted}: missing")
            return
        value = data[name]
        if isinstance(sub, dict):
            if value is None and raw.endswith("?"):
                continue
            _check(sub, value, dotted, errors)
        else:
            msg = _check_leaf(sub, value)
            if msg:
                errors.append(f"{dotted}: {msg}")
        if errors:
            return


def _check_leaf(leaf: Leaf, value: Any) -> str | None:
    kind = leaf.kind
    if kind == "number":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            hint = ""
            try:
                float(value)
                hint = " (YAML reads 1e14 as text: write 1.0e+14, with a dot and a signed exponent)"
            except (TypeError, ValueError):
                pass
            return f"must be a number, got {value!r}{hint}"
        return leaf.check(float(value)) if leaf.check else None
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            return f"must be an integer, got {value!r}"
        return leaf.check(value) if leaf.check else None
    if kind == "bool":
        return None if isinstance(value, bool) else f"must be true or false, got {value!r}"
    if kind == "str":
        return None if isinstance(value, str) and value else f"must be a non-empty string, got {value!r}"
    if kind == "enum":
        return None if value in leaf.choices else f"must be one of {', '.join(map(str, leaf.choices))}, got {value!r}"
    if kind == "list":
        return None if isinstance(value, list) else f"must be a list, got {value!r}"
    if kind == "vec3":
        ok = isinstance(value, list) and len(value) == 3 and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in value)
        return None if ok else f"must be a list of 3 finite numbers, got {value!r}"
    if kind == "time":
        try:
            iso_to_ns(str(value))
        except ValueError as exc:
            return f"must be an ISO-8601 UTC time like 2024-06-01T00:00:00Z ({exc})"
        return None
    raise AssertionError(kind)


def _cross_checks(d: dict) -> list[str]:
    errs = []
    if "chaser" in d:
        b = d["chaser"]["battery"]
        if b["min_soc"] >= b["initial_soc"]:
            errs.append(f"chaser.battery.min_soc: must be below initial_soc ({b['initial_soc']}), got {b['min_soc']}")
        fm = d["force_model"]["gravity"]
        if fm["model"] == "egm96" and fm.get("order", 0) > fm.get("degree", 0):
            errs.append(f"force_model.gravity.order: must be <= degree ({fm.get('degree')}), got {fm.get('order')}")
        for k, o in enumerate(d["gnss"].get("outages", [])):
            if not (isinstance(o, dict) and set(o) == {"start_days", "end_days", "spacecraft"}
                    and o["spacecraft"] in ("target", "chaser", "both") and o["end_days"] > o["start_days"]):
                errs.append(f"gnss.outages[{k}]: must be {{start_days, end_days > start_days, spacecraft: target|chaser|both}}, got {o!r}")
        for k, s in enumerate(d["ground"]["contacts"].get("stations", [])):
            need = {"name", "lat_deg", "lon_deg", "alt_km", "min_elevation_deg"}
            if not (isinstance(s, dict) and set(s) == need and -90 <= s["lat_deg"] <= 90 and 0 <= s["min_elevation_deg"] < 90):
                errs.append(f"ground.contacts.stations[{k}]: must be {{{', '.join(sorted(need))}}} with valid values, got {s!r}")
        if d["ground"]["contacts"]["mode"] == "stations" and not d["ground"]["contacts"].get("stations"):
            errs.append("ground.contacts.stations: mode is 'stations' but no station is given")
    return errs


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A validated scenario: its data (plain dicts), source text and path."""

    path: str
    text: str
    data: dict
    kind: str  # "mission" | "case"

    @property
    def name(self) -> str:
        return self.data["scenario" if self.kind == "mission" else "case"]["name"]

    @property
    def epoch_ns(self) -> int:
        return iso_to_ns(self.data["scenario" if self.kind == "mission" else "case"]["epoch_utc"])

    @property
    def seed(self) -> int:
        return int(self.data["scenario"]["seed"])

    @property
    def end_ns(self) -> int:
        return self.epoch_ns + round(self.data["scenario"]["duration_days"] * NS_PER_DAY)

    def with_overrides(self, *, days: float | None = None, seed: int | None = None) -> "Scenario":
        """A copy with the duration and/or seed replaced (command-line overrides)."""
        import copy

        data = copy.deepcopy(self.data)
        if days is not None:
            if not (days > 0 and math.isfinite(days)):
                raise ScenarioError(f"--days: must be > 0, got {days}")
            data["scenario"]["duration_days"] = float(days)
        if seed is not None:
            if seed < 0:
                raise ScenarioError(f"--seed: must be >= 0, got {seed}")
            data["scenario"]["seed"] = int(seed)
        text = self.text
        for key, value in (("duration_days", days), ("seed", seed)):
            if value is not None:
                text = _replace_scenario_value(text, key, repr(float(value)) if key == "duration_days" else str(int(value)))
        # the text must stay the exact scenario that runs (the manifest stores it; replay parses it)
        if parse(text, self.path, self.kind).data != data:
            raise ScenarioError(f"{self.path}: cannot apply --days/--seed to the scenario text")
        return Scenario(self.path, text, data, self.kind)


def _replace_scenario_value(text: str, key: str, value: str) -> str:
    """Replace ``key: value`` inside the top-level ``scenario:`` section, keeping comments."""
    import re

    lines = text.splitlines(keepends=True)
    inside = False
    for k, line in enumerate(lines):
        if re.match(r"^scenario:\s*(#.*)?$", line):
            inside = True
            continue
        if inside and re.match(r"^\S", line):
            break
        m = re.match(rf"^(\s+{key}:\s*)([^#\s]+)(.*)$", line.rstrip("\n")) if inside else None
        if m:
            lines[k] = f"{m.group(1)}{value}  # set on the command line (the file says {m.group(2)})\n"
            return "".join(lines)
    raise ScenarioError(f"scenario.{key}: not found in the scenario text")


def parse(text: str, path: str = "<string>", kind: str | None = None) -> Scenario:
    """Validate scenario text; raise ScenarioError (one line) on any problem."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        where = f" (line {line + 1})" if line is not None else ""
        raise ScenarioError(f"{path}: not valid YAML{where}: {getattr(exc, 'problem', exc)}") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: must be a YAML mapping")
    found = "case" if "case" in data else "mission"
    if kind is None:
        kind = found
    elif kind != found and ("case" in data or "scenario" in data):
        what = {"case": "a single-spacecraft propagation case (run it with epg propagate)",
                "mission": "a mission scenario (run it with epg run)"}
        raise ScenarioError(f"{path}: this is {what[found]}, not {what[kind].split(' (')[0]}")
    schema = CASE_SCHEMA if kind == "case" else MISSION_SCHEMA
    extras = _faults.split_extras(data, path, ScenarioError) if kind == "mission" else {}  # issue 11
    errors: list[str] = []
    _check(schema, data, "", errors)
    if not errors:
        errors = _cross_checks(data)
    if errors:
        raise ScenarioError(f"{path}: {errors[0]}")
    data.update(extras)  # issue 11: faults:, dispersions: (interfaces/faults.py)
    return Scenario(path=str(path), text=text, data=data, kind=kind)


def load(path: str | pathlib.Path, kind: str | None = None) -> Scenario:
    p = pathlib.Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read scenario ({exc.strerror})") from None
    return parse(text, str(path), kind)


def default_path() -> pathlib.Path:
    """The default scenario shipped with the project (scenarios/ep_gemini.yaml)."""
    here = pathlib.Path(__file__).resolve().parent.parent / "scenarios" / "ep_gemini.yaml"
    return here


def resolve(name_or_path: str | None) -> pathlib.Path:
    """A scenario argument: a path, or a name of a file in scenarios/ (with or without .yaml)."""
    if not name_or_path:
        return default_path()
    p = pathlib.Path(name_or_path)
    if p.exists():
        return p
    shipped = default_path().parent / (name_or_path if name_or_path.endswith(".yaml") else name_or_path + ".yaml")
    if shipped.exists():
        return shipped
    raise ScenarioError(f"{name_or_path}: no such scenario file (shipped ones: "
                        f"{', '.join(sorted(q.stem for q in default_path().parent.glob('*.yaml')))})")
