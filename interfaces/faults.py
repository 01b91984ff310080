"""Faults and dispersions of a mission scenario (issue 11): schema, typed plan, seeded draws.

Two optional top-level sections of a mission scenario (or of a fault profile in
``scenarios/faults/``, merged in by ``epg run --faults NAME``). The loader knows them through
``interfaces.scenario.register_section`` (:func:`validate_faults`, :func:`validate_dispersions`):
the typed values are ``MissionConfig.extensions["faults"]`` (a :class:`FaultPlan`) and
``["dispersions"]`` (a :class:`Dispersions`).

``faults:`` a list of given (deterministic or seeded) off-nominal events, each a mapping
with a ``kind``; times in days from the scenario epoch::

    faults:
      - {kind: misfire, burns: [3], probability: 0.0}         # accepted, never executed
      - {kind: misfire, probability: 0.1, reports: commanded}  # ... and reported as flown
      - {kind: cut_short, burns: [5], fraction: 0.5}           # stops after half the commanded time
      - {kind: stuck_off, start_days: 10.0, end_days: 12.0}    # no thrust in the window
      - {kind: degraded, start_days: 5.0, level_fraction: 0.7} # 70 % of the commanded thrust from then on
      - {kind: thruster_loss, start_days: 40.0}                # no thrust ever again
      - {kind: drag_area, spacecraft: chaser, drag_area_m2: 0.045}   # attitude difference
      - {kind: attitude_drag, spacecraft: chaser, charging_drag_area_m2: 0.039, firing_drag_area_m2: 0.01}
      - {kind: solar_activity, f107_sfu: 230.0, f107a_sfu: 230.0, ap: 15.0}
      - {kind: gnss_outage, spacecraft: chaser, start_days: 2.0, end_days: 2.5}
      - {kind: gnss_random_outages, spacecraft: both, per_day: 0.5, duration_min: 120.0}
      - {kind: gnss_outliers, spacecraft: both, probability: 0.001, error_m: 500.0}
      - {kind: ground_outage, start_days: 31.0, duration_days: 3.0}
      - {kind: missed_contacts, probability: 0.1, contacts: [4, 5]}
      - {kind: uplink_errors, drop_probability: 0.05, duplicate_probability: 0.05, bitflip_probability: 0.05,
         delay_probability: 0.05, delay_max_s: 20000.0}

``dispersions:`` random values drawn once per run (``per_run``; dotted keys of the
scenario, plus the thruster's error terms) and the thruster's per-firing noise
(``per_firing``, one-sigma values)::

    dispersions:
      per_run:
        chaser.mass_kg: {sigma: 0.04}                 # nominal + N(0, sigma), clipped at 3 sigma
        chaser.drag_area_m2: {sigma_fraction: 0.15}   # nominal * (1 + N(0, f)), clipped at 3 sigma
        force_model.drag.f107_f107a_sfu: {uniform: [70.0, 250.0]}   # F10.7 = F10.7A, one draw
        thruster.level_bias_fraction: {sigma: 0.02}   # thrust = commanded * (1 + bias)
      per_firing:
        thruster.level_sigma_fraction: 0.03
        thruster.pointing_sigma_deg: 0.5
      per_contact:                                    # one-sigma, drawn per contact
        ground.contact_start_sigma_s: 60.0            # contact k starts N(0, sigma) (3-sigma clip) late

Everything here is the truth's: the flight software and the ground keep the nominal
values (they do not know the drawn mass, area or thrust error), the simulator and the
ground segment inject them (``sim.truth``, ``ground.component``).

Randomness: the per-run draws come from a dedicated generator spawned from the run seed
(``tools.runtime.composition.rng_for(seed, "dispersions")``) and always consume the same
numbers per known key, in the fixed order of :data:`PER_RUN_KEYS`, whether a key is
dispersed or not: adding a dispersion never changes another's value, nor any other
component's numbers. Per-firing, per-contact, per-uplink and per-fix draws use
counter-based streams of (seed, stream, index), so they do not depend on the order in
which a run happens to ask for them (the truth rolls back and re-integrates).
"""
from __future__ import annotations

import copy
import dataclasses
import math
from typing import Any

import numpy as np

from interfaces.scenario_config import Invalid, MissionConfig, build
from interfaces.timeutil import NS_PER_DAY

SPACECRAFT = ("target", "chaser")
WHO = ("target", "chaser", "both")


class FaultSpecError(ValueError):
    """A bad ``faults:`` / ``dispersions:`` entry (the loader passes its ScenarioError instead)."""


# ---------------------------------------------------------------------------------- faults
#: What the thruster reports of a firing a fault emptied (``reports:`` of misfire, stuck_off and
#: thruster_loss): ``actual`` the delta-v it delivered (zero: the thruster controller sees the
#: fault), ``commanded`` the commanded one (it believes it fired: only the orbit tells).
REPORTS = ("actual", "commanded")


@dataclasses.dataclass(frozen=True)
class Misfire:
    """Firings accepted by the thruster but never executed (zero thrust; events as usual)."""

    burns: tuple[int, ...] = ()
    probability: float = 0.0
    reports: str = "actual"


@dataclasses.dataclass(frozen=True)
class CutShort:
    """Firings that stop after ``fraction`` of the commanded duration."""

    fraction: float
    burns: tuple[int, ...] = ()
    probability: float = 0.0


@dataclasses.dataclass(frozen=True)
class StuckOff:
    """No thrust between ``start_days`` and ``end_days`` (a firing there is accepted, flies nothing)."""

    start_days: float
    end_days: float
    reports: str = "actual"


@dataclasses.dataclass(frozen=True)
class Degraded:
    """Thrust ``level_fraction`` of the commanded one for firings starting from ``start_days``."""

    start_days: float
    level_fraction: float


@dataclasses.dataclass(frozen=True)
class ThrusterLoss:
    """The thruster produces nothing from ``start_days`` on (a firing in progress stops there)."""

    start_days: float
    reports: str = "actual"


@dataclasses.dataclass(frozen=True)
class DragArea:
    """Truth drag area of one spacecraft (e.g. an attitude the flight software does not model)."""

    spacecraft: str
    drag_area_m2: float


@dataclasses.dataclass(frozen=True)
class AttitudeDrag:
    """Truth drag (and SRP) area of the chaser by attitude mode: sun-pointing while charging,
    thrust-pointing while a firing executes (the truth knows its burns; the flight software
    and the ground keep the nominal scenario area).

    Physics: the drag force is -1/2 rho Cd A |v_rel| v_rel with A the area projected on the
    plane normal to the relative wind; the SRP force uses the area projected towards the Sun.
    For a 3U box (10 x 10 x 34 cm): 0.01 m^2 end face, 0.034 m^2 (~0.03) side face, 0.042 m^2
    two side faces at 45 deg (0.03 sqrt 2), 0.039 m^2 averaged over all attitudes (Cauchy: a
    convex body's mean projected area is its surface / 4, 0.156 / 4). Thrust-pointing along
    +-S puts the nozzle's end face into the flow (0.01 m^2); sun-pointing lets the velocity
    sweep over the body once per orbit (between the side face and the diagonal).

    The area is constant per integration segment (the truth splits at every firing start and
    stop): the firing area over the executed firing (to its true stop: a cut-short firing
    stops early), the charging area otherwise. SRP areas: the charging one defaults to the
    scenario's, the firing one to the charging one (no SRP change with mode).
    """

    spacecraft: str
    charging_drag_area_m2: float
    firing_drag_area_m2: float
    charging_srp_area_m2: float | None = None
    firing_srp_area_m2: float | None = None


@dataclasses.dataclass(frozen=True)
class SolarActivity:
    """Truth NRLMSISE-00 inputs: constant F10.7, 81-day F10.7A (sfu) and Ap."""

    f107_sfu: float
    f107a_sfu: float
    ap: float = 15.0


@dataclasses.dataclass(frozen=True)
class GnssOutage:
    """No GNSS fix of ``spacecraft`` in [start_days, end_days)."""

    spacecraft: str
    start_days: float
    end_days: float


@dataclasses.dataclass(frozen=True)
class GnssRandomOutages:
    """Outages of ``duration_min`` starting as a Poisson process of ``per_day`` per day."""

    spacecraft: str
    per_day: float
    duration_min: float


@dataclasses.dataclass(frozen=True)
class GnssOutliers:
    """A fix is an outlier with ``probability``: position off by ``error_m`` in a random direction."""

    spacecraft: str
    probability: float
    error_m: float


@dataclasses.dataclass(frozen=True)
class GroundOutage:
    """No contact (no downlink, no uplink) for ``duration_days`` from ``start_days``."""

    start_days: float
    duration_days: float


@dataclasses.dataclass(frozen=True)
class MissedContacts:
    """Contacts that do not happen: the given indices (0-based, in schedule order) and/or at random."""

    probability: float = 0.0
    contacts: tuple[int, ...] = ()


@dataclasses.dataclass(frozen=True)
class UplinkErrors:
    """Each uplink frame is dropped, duplicated or has one bit flipped, with these probabilities;
    or delayed (``delay_probability``): it goes up ``d`` after its creation time, d uniform
    on (0, delay_max_s] (held in a station queue or retransmitted: a short d lands later in
    the pass, a d beyond the contact interval stands for a later pass; the time is not
    snapped to a contact window).
    The flight software accepts a delayed authentic frame if it is still within its validity
    (sequence number above the last accepted one, age <= the uplink max age) and rejects it
    with an event otherwise (``tc_rejected_replay`` when a newer frame came first,
    ``tc_rejected_stale`` when too old)."""

    drop_probability: float = 0.0
    duplicate_probability: float = 0.0
    bitflip_probability: float = 0.0
    delay_probability: float = 0.0
    delay_max_s: float = 0.0


#: kind -> (class, {field: (type, lo, hi, required)}); times/probabilities bounded.
_P = ("number", 0.0, 1.0)
_DAYS = ("number", 0.0, 3650.0)
FAULT_KINDS: dict[str, tuple[type, dict]] = {
    "misfire": (Misfire, {"burns": ("burns",), "probability": _P, "reports": ("reports",)}),
    "cut_short": (CutShort, {"fraction": ("number", 0.0, 1.0, True), "burns": ("burns",), "probability": _P}),
    "stuck_off": (StuckOff, {"start_days": _DAYS + (True,), "end_days": _DAYS + (True,), "reports": ("reports",)}),
    "degraded": (Degraded, {"start_days": _DAYS + (True,), "level_fraction": ("number", 0.0, 1.0, True)}),
    "thruster_loss": (ThrusterLoss, {"start_days": _DAYS + (True,), "reports": ("reports",)}),
    "drag_area": (DragArea, {"spacecraft": ("sc", True), "drag_area_m2": ("number", 0.0, 10.0, True)}),
    "attitude_drag": (AttitudeDrag, {"spacecraft": ("sc", True), "charging_drag_area_m2": ("number", 0.0, 10.0, True),
                                     "firing_drag_area_m2": ("number", 0.0, 10.0, True),
                                     "charging_srp_area_m2": ("number", 0.0, 10.0),
                                     "firing_srp_area_m2": ("number", 0.0, 10.0)}),
    "solar_activity": (SolarActivity, {"f107_sfu": ("number", 0.0, 400.0, True),
                                       "f107a_sfu": ("number", 0.0, 400.0, True), "ap": ("number", 0.0, 400.0)}),
    "gnss_outage": (GnssOutage, {"spacecraft": ("who", True), "start_days": _DAYS + (True,),
                                 "end_days": _DAYS + (True,)}),
    "gnss_random_outages": (GnssRandomOutages, {"spacecraft": ("who", True), "per_day": ("number", 0.0, 100.0, True),
                                                "duration_min": ("number", 0.0, 14400.0, True)}),
    "gnss_outliers": (GnssOutliers, {"spacecraft": ("who", True), "probability": _P + (True,),
                                     "error_m": ("number", 0.0, 1.0e7, True)}),
    "ground_outage": (GroundOutage, {"start_days": _DAYS + (True,), "duration_days": ("number", 0.0, 3650.0, True)}),
    "missed_contacts": (MissedContacts, {"probability": _P, "contacts": ("burns",)}),
    "uplink_errors": (UplinkErrors, {"drop_probability": _P, "duplicate_probability": _P,
                                     "bitflip_probability": _P, "delay_probability": _P,
                                     "delay_max_s": ("number", 0.0, 30.0 * 86400.0)}),
}

THRUSTER_FAULTS = (Misfire, CutShort, StuckOff, Degraded, ThrusterLoss)


@dataclasses.dataclass(frozen=True)
class FaultPlan:
    """The validated ``faults:`` list, in file order."""

    faults: tuple = ()

    def of(self, *classes) -> list:
        return [f for f in self.faults if isinstance(f, classes)]

    def __bool__(self) -> bool:
        return bool(self.faults)


def _fail(key: str, msg: str):
    raise Invalid(key, msg)


def _one_line(error: type, where: str, fn, raw):
    """``fn(raw)``, its :class:`Invalid` turned into ``error("WHERE: KEY: MESSAGE")``."""
    try:
        return fn(raw)
    except Invalid as exc:
        raise error(f"{where}: {exc.key}: {exc.message}") from None


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def parse_faults(raw: Any, where: str, error: type = FaultSpecError) -> FaultPlan:
    """Validate a ``faults:`` list into a :class:`FaultPlan`; one-line ``error`` naming the key."""
    return _one_line(error, where, validate_faults, raw)


def validate_faults(raw: Any, key: str = "faults") -> FaultPlan:
    """The loader's validator of ``faults:`` (``interfaces.scenario.register_section``): a
    :class:`FaultPlan` or :class:`interfaces.scenario_config.Invalid` naming the dotted key."""
    if raw is None:
        return FaultPlan()
    if not isinstance(raw, list):
        _fail("faults", f"must be a list of mappings with a kind, got {raw!r}")
    out = []
    for k, entry in enumerate(raw):
        key = f"faults[{k}]"
        if not isinstance(entry, dict) or "kind" not in entry:
            _fail(key, f"must be a mapping with a kind (one of {', '.join(FAULT_KINDS)}), got {entry!r}")
        kind = entry["kind"]
        if kind not in FAULT_KINDS:
            _fail(f"{key}.kind", f"must be one of {', '.join(FAULT_KINDS)}, got {kind!r}")
        cls, fields = FAULT_KINDS[kind]
        args = {}
        for name in entry:
            if name != "kind" and name not in fields:
                _fail(f"{key}.{name}", f"unknown key for kind {kind} (known: {', '.join(fields)})")
        for name, spec in fields.items():
            dotted = f"{key}.{name}"
            required = spec[-1] is True
            if name not in entry:
                if required:
                    _fail(dotted, "missing")
                continue
            v = entry[name]
            if spec[0] == "number":
                if not _number(v):
                    _fail(dotted, f"must be a number, got {v!r}")
                if not spec[1] <= v <= spec[2]:
                    _fail(dotted, f"must be in [{spec[1]}, {spec[2]}], got {v}")
                args[name] = float(v)
            elif spec[0] == "burns":
                if not (isinstance(v, list) and all(isinstance(b, int) and not isinstance(b, bool) and b >= 0
                                                    for b in v)):
                    _fail(dotted, f"must be a list of integers >= 0, got {v!r}")
                args[name] = tuple(v)
            elif spec[0] == "reports":
                if v not in REPORTS:
                    _fail(dotted, f"must be one of {', '.join(REPORTS)}, got {v!r}")
                args[name] = v
            elif spec[0] in ("sc", "who"):
                choices = SPACECRAFT if spec[0] == "sc" else WHO
                if v not in choices:
                    _fail(dotted, f"must be one of {', '.join(choices)}, got {v!r}")
                args[name] = v
        if kind == "attitude_drag" and args["spacecraft"] != "chaser":
            _fail(f"{key}.spacecraft", f"must be chaser (only the chaser fires), got {args['spacecraft']!r}")
        if kind == "uplink_errors" and args.get("delay_probability", 0.0) > 0 and not args.get("delay_max_s", 0.0) > 0:
            _fail(f"{key}.delay_max_s", "must be > 0 when delay_probability is > 0")
        if "end_days" in args and args["end_days"] <= args["start_days"]:
            _fail(f"{key}.end_days", f"must be > start_days ({args['start_days']}), got {args['end_days']}")
        out.append(cls(**args))
    return FaultPlan(tuple(out))


# ---------------------------------------------------------------------------------- dispersions
#: Every per-run key, in the fixed draw order (append only: never reorder, it changes every run),
#: with the bounds a drawn value is clipped to (physical limits).
PER_RUN_KEYS: dict[str, tuple[float, float]] = {
    "target.mass_kg": (0.1, 100.0), "target.drag_area_m2": (0.0, 10.0), "target.cd": (0.0, 10.0),
    "target.srp_area_m2": (0.0, 10.0), "target.cr": (0.0, 2.0),
    "chaser.mass_kg": (0.1, 100.0), "chaser.drag_area_m2": (0.0, 10.0), "chaser.cd": (0.0, 10.0),
    "chaser.srp_area_m2": (0.0, 10.0), "chaser.cr": (0.0, 2.0),
    "chaser.separation.delta_a_km": (-100.0, 100.0), "chaser.separation.delta_e": (-0.1, 0.1),
    "force_model.drag.f107_sfu": (0.0, 400.0), "force_model.drag.f107a_sfu": (0.0, 400.0),
    "force_model.drag.f107_f107a_sfu": (0.0, 400.0),  # one draw for both F10.7 and F10.7A
    "force_model.drag.ap": (0.0, 400.0),
    "gnss.sigma_pos_m": (0.0, 1.0e4), "gnss.sigma_vel_m_s": (0.0, 100.0),
    "thruster.level_bias_fraction": (-1.0, 1.0),  # truth thrust = commanded * (1 + bias)
    "thruster.isp_bias_fraction": (-0.9, 1.0),    # truth Isp = nominal * (1 + bias)
    "thruster.pointing_bias_deg": (0.0, 90.0),    # cone angle of the thrust axis (per run)
}
#: Drawn alongside the pointing bias: its clock angle about the commanded axis, uniform.
POINTING_CLOCK_KEY = "thruster.pointing_bias_clock_deg"
#: Nominal values of the thruster error terms (they are not scenario keys).
THRUSTER_NOMINAL = {"thruster.level_bias_fraction": 0.0, "thruster.isp_bias_fraction": 0.0,
                    "thruster.pointing_bias_deg": 0.0}
PER_FIRING_KEYS = {"thruster.level_sigma_fraction": (0.0, 1.0), "thruster.pointing_sigma_deg": (0.0, 30.0)}
#: Per-contact one-sigma values: the start of cadence contact k is shifted by
#: sigma * clip(N(0, 1), +-3), the normal a counter draw of (run seed, k) (:func:`contact_shift_s`).
PER_CONTACT_KEYS = {"ground.contact_start_sigma_s": (0.0, 1800.0)}


@dataclasses.dataclass(frozen=True)
class Dist:
    """One per-run distribution: ``normal`` (nominal + N(0, a)), ``normal_fraction``
    (nominal (1 + N(0, a))), both clipped at 3 sigma, or ``uniform`` on [a, b]."""

    kind: str
    a: float
    b: float = 0.0

    def value(self, nominal: float, z: float, u: float) -> float:
        zc = max(-3.0, min(3.0, z))
        if self.kind == "normal":
            return nominal + self.a * zc
        if self.kind == "normal_fraction":
            return nominal * (1.0 + self.a * zc)
        return self.a + (self.b - self.a) * u


@dataclasses.dataclass(frozen=True)
class Dispersions:
    """The validated ``dispersions:`` section."""

    per_run: tuple[tuple[str, Dist], ...] = ()
    per_firing: tuple[tuple[str, float], ...] = ()
    per_contact: tuple[tuple[str, float], ...] = ()

    def firing_sigma(self, key: str) -> float:
        return dict(self.per_firing).get(key, 0.0)

    def contact_sigma(self, key: str) -> float:
        return dict(self.per_contact).get(key, 0.0)

    def __bool__(self) -> bool:
        return bool(self.per_run or self.per_firing or self.per_contact)


def parse_dispersions(raw: Any, where: str, error: type = FaultSpecError) -> Dispersions:
    """Validate a ``dispersions:`` section; one-line ``error`` naming the dotted key."""
    return _one_line(error, where, validate_dispersions, raw)


def validate_dispersions(raw: Any, key: str = "dispersions") -> Dispersions:
    """The loader's validator of ``dispersions:`` (``interfaces.scenario.register_section``): a
    :class:`Dispersions` or :class:`interfaces.scenario_config.Invalid` naming the dotted key."""
    if raw is None:
        return Dispersions()
    if not isinstance(raw, dict):
        _fail("dispersions", f"must be a mapping with per_run, per_firing and/or per_contact, got {raw!r}")
    for k in raw:
        if k not in ("per_run", "per_firing", "per_contact"):
            _fail(f"dispersions.{k}", "unknown key (known here: per_contact, per_firing, per_run)")
    per_run = []
    pr = raw.get("per_run") or {}
    if not isinstance(pr, dict):
        _fail("dispersions.per_run", f"must be a mapping of dotted keys, got {pr!r}")
    for key, spec in pr.items():
        dotted = f"dispersions.per_run.{key}"
        if key not in PER_RUN_KEYS:
            _fail(dotted, f"unknown key (known: {', '.join(PER_RUN_KEYS)})")
        if not (isinstance(spec, dict) and len(spec) == 1):
            _fail(dotted, f"must be one of {{sigma: S}}, {{sigma_fraction: F}}, {{uniform: [LO, HI]}}, got {spec!r}")
        (name, val), = spec.items()
        lo, hi = PER_RUN_KEYS[key]
        if name in ("sigma", "sigma_fraction"):
            if not (_number(val) and val >= 0):
                _fail(f"{dotted}.{name}", f"must be a number >= 0, got {val!r}")
            if name == "sigma_fraction" and val > 1.0 / 3.0:
                _fail(f"{dotted}.{name}", f"must be <= 1/3 (3 sigma keeps the sign), got {val}")
            per_run.append((key, Dist("normal" if name == "sigma" else "normal_fraction", float(val))))
        elif name == "uniform":
            if not (isinstance(val, list) and len(val) == 2 and all(_number(x) for x in val) and val[0] <= val[1]):
                _fail(f"{dotted}.uniform", f"must be [LO, HI] with LO <= HI, got {val!r}")
            if not (lo <= val[0] and val[1] <= hi):
                _fail(f"{dotted}.uniform", f"must lie in [{lo}, {hi}], got {val!r}")
            per_run.append((key, Dist("uniform", float(val[0]), float(val[1]))))
        else:
            _fail(f"{dotted}.{name}", "unknown distribution (known: sigma, sigma_fraction, uniform)")
    if "force_model.drag.f107_f107a_sfu" in pr and ({"force_model.drag.f107_sfu", "force_model.drag.f107a_sfu"} & set(pr)):
        _fail("dispersions.per_run.force_model.drag.f107_f107a_sfu",
              "sets F10.7 and F10.7A together: do not also disperse f107_sfu or f107a_sfu")
    return Dispersions(tuple(per_run), _sigmas(raw, "per_firing", PER_FIRING_KEYS),
                       _sigmas(raw, "per_contact", PER_CONTACT_KEYS))


def _sigmas(raw: dict, section: str, known: dict) -> tuple[tuple[str, float], ...]:
    """A ``{key: one-sigma number}`` section (``per_firing``, ``per_contact``), validated."""
    pf = raw.get(section) or {}
    if not isinstance(pf, dict):
        _fail(f"dispersions.{section}", f"must be a mapping, got {pf!r}")
    out = []
    for key, val in pf.items():
        dotted = f"dispersions.{section}.{key}"
        if key not in known:
            _fail(dotted, f"unknown key (known: {', '.join(known)})")
        lo, hi = known[key]
        if not (_number(val) and lo <= val <= hi):
            _fail(dotted, f"must be a number in [{lo}, {hi}], got {val!r}")
        out.append((key, float(val)))
    return tuple(out)


def _get(data: dict, dotted: str) -> float:
    if dotted in THRUSTER_NOMINAL:
        return THRUSTER_NOMINAL[dotted]
    if dotted == "force_model.drag.f107_f107a_sfu":
        dotted = "force_model.drag.f107_sfu"
    node = data
    for part in dotted.split("."):
        node = node[part]
    return float(node)


def draw(dispersions: Dispersions, rng: np.random.Generator, data: dict | None = None) -> dict[str, float]:
    """Per-run values {dotted key: value} (only the dispersed keys, plus the pointing clock angle).

    ``data`` gives the nominal values (a validated mission scenario's data); draws use
    two numbers per known key in :data:`PER_RUN_KEYS` order, dispersed or not, so a key's
    value depends only on the seed and its own distribution.
    """
    specs = dict(dispersions.per_run)
    out: dict[str, float] = {}
    for key, (lo, hi) in PER_RUN_KEYS.items():
        z, u = float(rng.standard_normal()), float(rng.random())
        if key not in specs:
            continue
        nominal = _get(data, key) if data is not None else THRUSTER_NOMINAL.get(key, 0.0)
        val = specs[key].value(nominal, z, u)
        if key == "thruster.pointing_bias_deg":
            val = min(hi, abs(val))    # a cone angle: |N(0, sigma)|
            out[key] = val
            # clock angle about the commanded axis, uniform: the unused one of the two numbers
            free = u if specs[key].kind != "uniform" else 0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))
            out[POINTING_CLOCK_KEY] = 360.0 * free
        else:
            out[key] = min(hi, max(lo, val))
    return out


# ---------------------------------------------------------------------------------- counter streams
_M64 = (1 << 64) - 1


def counter_uniform(seed: int, stream: int, index) -> np.ndarray:
    """Uniform [0, 1) numbers that depend only on (seed, stream, index) (SplitMix64 finaliser).

    ``index`` is an int or an integer array (a firing id, a contact index, a fix index):
    the value never depends on which other indices were asked for, or in which order.
    """
    idx = np.asarray(index, dtype=np.uint64)
    with np.errstate(over="ignore"):
        x = (np.uint64(seed & _M64) * np.uint64(0x9E3779B97F4A7C15)
             + np.uint64((stream * 0xD1B54A32D192ED03) & _M64) + idx * np.uint64(0xBF58476D1CE4E5B9))
        x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        x = x ^ (x >> np.uint64(31))
    return (x >> np.uint64(11)).astype(np.float64) / float(1 << 53)


def counter_normal(seed: int, stream: int, index) -> np.ndarray:
    """Standard normal numbers from two counter streams (Box-Muller; streams of their own)."""
    u1 = counter_uniform(seed, 1000 + 2 * stream, index)
    u2 = counter_uniform(seed, 1001 + 2 * stream, index)
    return np.sqrt(-2.0 * np.log1p(-u1)) * np.cos(2.0 * math.pi * u2)


#: Counter streams (never renumber: it changes every seeded run).
STREAM_MISFIRE, STREAM_CUT, STREAM_LEVEL, STREAM_POINT_CONE, STREAM_POINT_CLOCK = 1, 2, 3, 4, 5
STREAM_CONTACT, STREAM_UPLINK, STREAM_UPLINK_BIT = 6, 7, 8
STREAM_CONTACT_SHIFT = 9            # normal: counter streams 1018, 1019
STREAM_UPLINK_DELAY = 9000          # +0 pick, +1 delay (uniform)
STREAM_OUTLIER = 10      # + 10 * fault index + 3 * spacecraft index (+0 pick, +1..3 direction)
STREAM_GNSS_OUTAGE = 500  # + fault index
#: GNSS outlier streams of a fault at index >= OUTLIER_NARROW_FAULTS: STREAM_OUTLIER's range
#: would reach the uplink-corruption streams 70..72 at fault index 6 (and the outage streams
#: at 49), so those faults use a range of their own (the first six keep theirs: never renumber).
OUTLIER_NARROW_FAULTS = 6
STREAM_OUTLIER_WIDE = 100_000  # + 10 * fault index + 3 * spacecraft index


def outlier_stream(fault_index: int, spacecraft_index: int) -> int:
    """Base counter stream of a GNSS outlier fault's draws for one spacecraft (target 0,
    chaser 1): +0 the hit pick (uniform), +1..+3 the error direction (normals)."""
    base = STREAM_OUTLIER if fault_index < OUTLIER_NARROW_FAULTS else STREAM_OUTLIER_WIDE
    return base + 10 * fault_index + 3 * spacecraft_index


def contact_shift_s(seed: int, index, sigma_s: float) -> np.ndarray:
    """Start shift (s) of cadence contact ``index`` (0-based, schedule order): ``sigma_s``
    times a standard normal of (seed, index) clipped at 3 sigma (a ground-station schedule
    or pass-prediction error; counter-based, so independent of the order of asking)."""
    return sigma_s * np.clip(counter_normal(seed, STREAM_CONTACT_SHIFT, index), -3.0, 3.0)


def uplink_delay_s(seed: int, seq: int, fault: UplinkErrors) -> float | None:
    """Delay (s) of uplink frame ``seq`` under ``fault``, or None when it is not delayed:
    delayed with ``delay_probability``, by d uniform on (0, delay_max_s]."""
    if not fault.delay_probability or float(counter_uniform(seed, STREAM_UPLINK_DELAY, seq)) >= fault.delay_probability:
        return None
    return fault.delay_max_s * (1.0 - float(counter_uniform(seed, STREAM_UPLINK_DELAY + 1, seq)))


# ---------------------------------------------------------------------------------- the run plan
@dataclasses.dataclass(frozen=True)
class RunPlan:
    """What a run injects: the fault plan, the dispersions, the drawn values, the truth data."""

    seed: int
    faults: FaultPlan
    dispersions: Dispersions
    drawn: dict
    truth_data: dict        # the scenario data the simulator flies (drawn values and given faults applied)
    gnss_outages_drawn: tuple = ()   # the random GNSS outages' schedule ({start_days, end_days, spacecraft})
    #: ``truth_data`` as the typed config the simulator receives (validated like any scenario)
    truth_config: MissionConfig | None = None

    @property
    def thruster(self) -> dict:
        """Per-run thruster error terms (nominal 0 when not dispersed)."""
        return {k: self.drawn.get(k, v) for k, v in {**THRUSTER_NOMINAL, POINTING_CLOCK_KEY: 0.0}.items()}

    def describe(self) -> list[tuple[str, str]]:
        """(event id, text): one per drawn value, per fault and per drawn GNSS outage (the run's events)."""
        lines = [("dispersion_drawn", f"{k} = {v:.6g}") for k, v in self.drawn.items()]
        lines += [("fault_planned", f"{type(f).__name__}: " + ", ".join(f"{k}={v}" for k, v in dataclasses.asdict(f).items()))
                  for f in self.faults.faults]
        lines += [("dispersion_per_contact", f"{k}: one sigma {v:.6g}, drawn per contact from (seed, contact index)")
                  for k, v in self.dispersions.per_contact]
        lines += [("gnss_outage_drawn", f"spacecraft={o['spacecraft']}, days {o['start_days']:.4f}-{o['end_days']:.4f}")
                  for o in self.gnss_outages_drawn]
        return lines

    def manifest(self) -> dict:
        out = {"dispersions_drawn": dict(self.drawn),
               "faults": [{"kind": _kind_of(f), **dataclasses.asdict(f)} for f in self.faults.faults],
               "gnss_outages_drawn": list(self.gnss_outages_drawn)}
        if self.dispersions.per_contact:
            out["dispersions_per_contact"] = dict(self.dispersions.per_contact)
        return out


def _kind_of(fault) -> str:
    return next(k for k, (cls, _) in FAULT_KINDS.items() if isinstance(fault, cls))


def random_gnss_outages(fault: GnssRandomOutages, seed: int, index: int, duration_days: float) -> list[dict]:
    """A Poisson schedule of outages over the run (exponential gaps from counter streams)."""
    out = []
    if fault.per_day <= 0:
        return out
    t, k = 0.0, 0
    while True:
        u = float(counter_uniform(seed, STREAM_GNSS_OUTAGE + index, k))
        t += -math.log1p(-u) / fault.per_day
        if t >= duration_days:
            return out
        out.append({"start_days": t, "end_days": t + fault.duration_min / 1440.0, "spacecraft": fault.spacecraft})
        t += fault.duration_min / 1440.0
        k += 1


def run_plan(config: MissionConfig, data: dict, seed: int, rng: np.random.Generator,
             where: str = "scenario") -> RunPlan:
    """The plan of one run from a validated mission scenario (typed ``config`` and its plain
    ``data``, ``Scenario.config`` / ``Scenario.data``) and its seed.

    ``rng`` is the dispersions' own generator (``composition.rng_for(seed, "dispersions")``).
    Nominal values come from ``config`` (defaults included); the truth's config is ``data``
    with the drawn values and given faults applied, built again by the one validator
    (``truth_config``; the extensions are the scenario's).
    """
    faults = config.extensions.get("faults") or FaultPlan()
    disp = config.extensions.get("dispersions") or Dispersions()
    drawn = draw(disp, rng, config)
    d = copy.deepcopy(data)
    for key, val in drawn.items():
        if key.startswith("thruster.") or key == POINTING_CLOCK_KEY:
            continue
        if key == "force_model.drag.f107_f107a_sfu":
            d["force_model"]["drag"]["f107_sfu"] = d["force_model"]["drag"]["f107a_sfu"] = val
            continue
        parts = key.split(".")
        node = d
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = val
    for f in faults.of(DragArea):
        d[f.spacecraft]["drag_area_m2"] = f.drag_area_m2
    for f in faults.of(AttitudeDrag):   # the charging attitude's areas; the truth swaps in the firing ones
        d[f.spacecraft]["drag_area_m2"] = f.charging_drag_area_m2
        if f.charging_srp_area_m2 is not None:
            d[f.spacecraft]["srp_area_m2"] = f.charging_srp_area_m2
    for f in faults.of(SolarActivity):
        if d["force_model"].get("drag"):
            d["force_model"]["drag"].update(f107_sfu=f.f107_sfu, f107a_sfu=f.f107a_sfu, ap=f.ap)
    outages = list(d["gnss"].get("outages", []))
    outages += [{"start_days": f.start_days, "end_days": f.end_days, "spacecraft": f.spacecraft}
                for f in faults.of(GnssOutage)]
    randoms = [o for k, f in enumerate(faults.of(GnssRandomOutages))
               for o in random_gnss_outages(f, seed, k, float(d["scenario"]["duration_days"]))]
    outages += randoms
    if outages:
        d["gnss"]["outages"] = outages
    plain = {k: v for k, v in d.items() if k not in config.extensions and k != "extensions"}
    try:
        truth = dataclasses.replace(build(MissionConfig, plain), extensions=config.extensions)
    except Invalid as exc:   # e.g. more GNSS outages drawn than a scenario may list
        raise FaultSpecError(f"{where}: the drawn truth: {exc.key}: {exc.message}") from None
    return RunPlan(seed, faults, disp, drawn, d, tuple(randoms), truth)


#: The dispersions' spawn key under the run seed (``tools.runtime.composition.RNG_KEYS["dispersions"]``).
DISPERSIONS_SPAWN_KEY = 4


def dispersion_rng(seed: int) -> np.random.Generator:
    """The dispersions' own generator (same as ``composition.rng_for(seed, "dispersions")``)."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(DISPERSIONS_SPAWN_KEY,))))


def manifest_entries(scenario) -> dict[str, str]:
    """Manifest keys of a run with faults or dispersions: the drawn values and the fault list (JSON)."""
    import json

    ext = scenario.config.extensions
    if not (ext.get("faults") or ext.get("dispersions")):
        return {}
    plan = run_plan(scenario.config, scenario.data, scenario.seed, dispersion_rng(scenario.seed), scenario.path)
    return {k: json.dumps(v) for k, v in plan.manifest().items()}


def window_ns(epoch_ns: int, start_days: float, end_days: float) -> tuple[int, int]:
    return epoch_ns + round(start_days * NS_PER_DAY), epoch_ns + round(end_days * NS_PER_DAY)
