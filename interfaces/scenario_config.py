"""The typed scenario: frozen sections whose fields carry their own checks (the one validator).

Every section of a scenario file is a frozen, slotted dataclass below; each field is declared
with the check of its value (type, physical bounds, choices), so the class *is* the schema and
nothing else validates a scenario. :func:`build` turns a parsed YAML mapping into the typed
configuration or raises :class:`Invalid` naming the dotted key (``chaser.thruster.thrust_n``);
``interfaces.scenario`` adds the file name and the one-line format. Components receive these
objects already validated and never see the raw YAML.

Access: attributes (``cfg.chaser.thruster.thrust_n``), or, for code written against the
mapping form, ``cfg["chaser"]["thruster"]["thrust_n"]``: a section is a read-only
``Mapping`` whose keys are the fields given a value (an optional key left out is absent, so
``section.get("key_file")`` is None and ``section.get("window", 64)`` behaves as on a dict).

Adding a key: add a field with its check to the section's class (``number(gt=0.0)``, ...),
with a default if it may be left out; a cross-field rule goes into the section's ``_cross``.
Adding a whole top-level section owned by another module: ``interfaces.scenario.register_section``.

Units follow the key names (km, deg, days, min only where the key says so; SI otherwise).
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import math
import re
from collections.abc import Mapping
from typing import Any

from interfaces.timeutil import NS_PER_DAY, iso_to_ns

#: Bounds shared by several keys.
MAX_DURATION_DAYS = 1096.0          # three years: longer runs are not what this framework models
MIN_DURATION_DAYS = 0.001           # 86.4 s: shorter runs have no GNSS fix or grant to speak of
MAX_ECCENTRICITY = 0.1              # the near-circular relative-motion framework (issue 9)
MIN_PERIGEE_ALT_KM = 100.0          # below this the orbit re-enters within one revolution
R_EARTH_KM = 6378.137
MAX_LIST = 1000                     # entries of a list (outages, stations): bounded work per entry
MAX_TEXT = 128                      # characters of a text value
NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")   # names: no path separators, no '..'
ENV_VAR_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")


class Invalid(Exception):
    """A scenario value is refused: ``key`` is the dotted key, ``message`` what is wrong."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"{key}: {message}")
        self.key = key
        self.message = message


def show(value: Any, limit: int = 60) -> str:
    """``repr`` of a value for an error line: one line, at most ``limit`` characters."""
    try:
        text = repr(value)
    except RecursionError:  # pragma: no cover - a structure too deep to print
        text = f"<{type(value).__name__}>"
    text = text.replace("\n", " ")
    return text if len(text) <= limit else text[: limit - 3] + "..."


def one_line(text: str, limit: int = 100) -> str:
    """``text`` made printable on one line (escapes if needed), at most ``limit`` characters."""
    text = str(text)
    if not text.isprintable():
        text = repr(text)[1:-1]
    return text if len(text) <= limit else text[: limit - 3] + "..."


# ---------------------------------------------------------------------- field declarations
@dataclasses.dataclass(frozen=True)
class Spec:
    """How one field's raw value is checked and converted (see the helpers below)."""

    kind: str  # number | int | bool | str | enum | time | vec3 | section | tagged | list
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple = ()
    cls: type | None = None        # section class, or list entry class
    tags: tuple = ()               # tagged: ((tag, class), ...)
    tag_key: str = ""
    max_len: int = MAX_TEXT
    pattern: re.Pattern | None = None
    pattern_doc: str = ""
    nullable: bool = False         # null allowed (means: not given)


def _field(spec: Spec, default: Any = dataclasses.MISSING) -> Any:
    if default is dataclasses.MISSING:
        return dataclasses.field(metadata={"spec": spec})
    return dataclasses.field(default=default, metadata={"spec": spec})


def number(*, ge=None, gt=None, le=None, lt=None, default=dataclasses.MISSING) -> Any:
    """A finite real number (int or float in YAML, stored as float) within the bounds."""
    return _field(Spec("number", lo=gt if gt is not None else ge, lo_open=gt is not None,
                       hi=lt if lt is not None else le, hi_open=lt is not None), default)


def integer(*, ge=None, le=None, default=dataclasses.MISSING) -> Any:
    return _field(Spec("int", lo=ge, hi=le), default)


def boolean(default=dataclasses.MISSING) -> Any:
    return _field(Spec("bool"), default)


def text(*, pattern: re.Pattern | None = None, doc: str = "", max_len: int = MAX_TEXT,
         default=dataclasses.MISSING) -> Any:
    """A non-empty one-line string (printable, at most ``max_len`` characters)."""
    return _field(Spec("str", pattern=pattern, pattern_doc=doc, max_len=max_len), default)


def choice(*choices: str, default=dataclasses.MISSING) -> Any:
    return _field(Spec("enum", choices=choices), default)


def utc_time() -> Any:
    """An ISO-8601 UTC time inside the time-scale tables (``interfaces.astro.timescales``)."""
    return _field(Spec("time"))


def vec3() -> Any:
    return _field(Spec("vec3"))


def section(cls: type, *, optional: bool = False) -> Any:
    """A nested section; ``optional``: may be null or left out (then None)."""
    return _field(Spec("section", cls=cls, nullable=optional), None if optional else dataclasses.MISSING)


def tagged(tag_key: str, **classes: type) -> Any:
    """A section whose class is chosen by its ``tag_key`` value (e.g. ``gravity.model``)."""
    return _field(Spec("tagged", tag_key=tag_key, tags=tuple(classes.items())))


def entries(cls: type, *, max_len: int = MAX_LIST) -> Any:
    """A list of sections (may be left out: empty)."""
    return _field(Spec("list", cls=cls, max_len=max_len), ())


# ---------------------------------------------------------------------- section base
_FIELDS: dict[type, tuple] = {}


def _fields(cls: type) -> tuple:
    out = _FIELDS.get(cls)
    if out is None:
        out = _FIELDS[cls] = tuple((f.name, f.metadata["spec"], f.default) for f in dataclasses.fields(cls)
                                   if "spec" in f.metadata)
    return out


class Section(Mapping):
    """Base of every scenario section: frozen fields, readable as a read-only mapping.

    The mapping view holds the fields that have a value (None means "not given").
    """

    __slots__ = ()

    def __getitem__(self, key: str) -> Any:
        if isinstance(key, str) and key in _names(type(self)):
            value = getattr(self, key)
            if value is not None:
                return value
        raise KeyError(key)

    def __iter__(self):
        return (n for n in _names(type(self)) if getattr(self, n) is not None)

    def __len__(self) -> int:
        return sum(1 for _ in self)

    def _cross(self) -> tuple[str, str] | None:
        """Cross-field rule of the section: ``(relative key, message)`` if broken."""
        return None

    def as_dict(self) -> dict:
        """Plain nested dict/list copy (for printing or diffing; components use the section)."""
        def plain(v):
            if isinstance(v, Section):
                return v.as_dict()
            if isinstance(v, tuple):
                return [plain(x) for x in v]
            return v
        return {k: plain(v) for k, v in self.items()}


_NAMES: dict[type, tuple] = {}


def _names(cls: type) -> tuple:
    out = _NAMES.get(cls)
    if out is None:
        out = _NAMES[cls] = tuple(f[0] for f in _fields(cls))
    return out


def sect(cls: type) -> type:
    """Class decorator: a frozen, slotted, keyword-only dataclass section."""
    return dataclasses.dataclass(frozen=True, slots=True, kw_only=True)(cls)


# ---------------------------------------------------------------------- the builder
def _join(path: str, key: Any) -> str:
    return f"{path}.{key}" if path else str(key)


def build(cls: type, raw: Any, path: str = "") -> Any:
    """Check ``raw`` (parsed YAML) against section ``cls``; the typed section or :class:`Invalid`."""
    if not isinstance(raw, dict):
        raise Invalid(path or "top level", f"must be a mapping, got {show(raw)}")
    fields = _fields(cls)
    names = _names(cls)
    for key in raw:
        if key not in names:
            raise Invalid(_join(path, one_line(key, 40) if isinstance(key, str) else show(key, 40)),
                          f"unknown key (known here: {', '.join(sorted(names))})")
    kw = {}
    for name, spec, default in fields:
        key = _join(path, name)
        if name not in raw:
            if default is dataclasses.MISSING:
                raise Invalid(key, "missing")
            continue
        value = raw[name]
        if value is None and spec.nullable:
            continue
        kw[name] = _convert(spec, value, key)
    obj = cls(**kw)
    broken = obj._cross()
    if broken:
        raise Invalid(_join(path, broken[0]), broken[1])
    return obj


def _bounds(spec: Spec, x: float) -> str | None:
    if spec.lo is not None and (x <= spec.lo if spec.lo_open else x < spec.lo):
        return f"must be {'>' if spec.lo_open else '>='} {spec.lo:g}, got {x:g}"
    if spec.hi is not None and (x >= spec.hi if spec.hi_open else x > spec.hi):
        return f"must be {'<' if spec.hi_open else '<='} {spec.hi:g}, got {x:g}"
    return None


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _convert(spec: Spec, v: Any, key: str) -> Any:
    kind = spec.kind
    if kind == "number":
        if not _is_number(v):
            hint = ""
            if isinstance(v, str):
                try:
                    float(v)
                    hint = " (YAML reads 1e14 as text: write 1.0e+14, with a dot and a signed exponent)"
                except ValueError:
                    pass
            raise Invalid(key, f"must be a number, got {show(v)}{hint}")
        try:
            x = float(v)
        except OverflowError:
            raise Invalid(key, f"must be a finite number, got {show(v)}") from None
        if not math.isfinite(x):
            raise Invalid(key, f"must be finite, got {x}")
        msg = _bounds(spec, x)
        if msg:
            raise Invalid(key, msg)
        return x
    if kind == "int":
        if isinstance(v, bool) or not isinstance(v, int):
            raise Invalid(key, f"must be an integer, got {show(v)}")
        msg = _bounds(spec, v)
        if msg:
            raise Invalid(key, msg)
        return v
    if kind == "bool":
        if not isinstance(v, bool):
            raise Invalid(key, f"must be true or false, got {show(v)}")
        return v
    if kind == "str":
        if not isinstance(v, str) or not v:
            raise Invalid(key, f"must be a non-empty string, got {show(v)}")
        if len(v) > spec.max_len:
            raise Invalid(key, f"must be at most {spec.max_len} characters, got {len(v)}")
        if not v.isprintable():
            raise Invalid(key, f"must be printable text on one line, got {show(v)}")
        if spec.pattern is not None and not spec.pattern.fullmatch(v):
            raise Invalid(key, f"must be {spec.pattern_doc}, got {show(v)}")
        return v
    if kind == "enum":
        if not isinstance(v, str) or v not in spec.choices:
            raise Invalid(key, f"must be one of {', '.join(spec.choices)}, got {show(v)}")
        return v
    if kind == "vec3":
        if not (isinstance(v, list) and len(v) == 3 and all(_is_number(x) for x in v)):
            raise Invalid(key, f"must be a list of 3 finite numbers, got {show(v)}")
        try:
            out = tuple(float(x) for x in v)
        except OverflowError:
            out = (math.inf,)
        if not all(math.isfinite(x) for x in out):
            raise Invalid(key, f"must be a list of 3 finite numbers, got {show(v)}")
        return out
    if kind == "time":
        return _utc_time(v, key)
    if kind == "section":
        return build(spec.cls, v, key)
    if kind == "tagged":
        if not isinstance(v, dict):
            raise Invalid(key, f"must be a mapping, got {show(v)}")
        tags = dict(spec.tags)
        tag = v.get(spec.tag_key)
        if not isinstance(tag, str) or tag not in tags:
            raise Invalid(_join(key, spec.tag_key), f"must be one of {', '.join(tags)}, got {show(tag)}")
        return build(tags[tag], v, key)
    if kind == "list":
        if not isinstance(v, list):
            raise Invalid(key, f"must be a list, got {show(v)}")
        if len(v) > spec.max_len:
            raise Invalid(key, f"must have at most {spec.max_len} entries, got {len(v)}")
        return tuple(build(spec.cls, item, f"{key}[{k}]") for k, item in enumerate(v))
    raise AssertionError(kind)


def _utc_time(v: Any, key: str) -> str:
    """ISO-8601 UTC text (a YAML timestamp is accepted and written back as text)."""
    if isinstance(v, _dt.datetime):
        if v.tzinfo is None:
            v = v.replace(tzinfo=_dt.timezone.utc)  # YAML timestamps without zone are UTC
        v = v.astimezone(_dt.timezone.utc).isoformat().replace("+00:00", "Z")
    if not isinstance(v, str) or len(v) > 64:
        raise Invalid(key, f"must be an ISO-8601 UTC time like 2024-06-01T00:00:00Z, got {show(v)}")
    try:
        t_ns = iso_to_ns(v)
    except (ValueError, OverflowError) as exc:
        raise Invalid(key, f"must be an ISO-8601 UTC time like 2024-06-01T00:00:00Z ({exc})") from None
    first, end = time_table_range_ns()
    if not first <= t_ns < end:
        raise Invalid(key, f"must be inside the time-scale tables, {iso_day(first)} .. {iso_day(end)} "
                           f"(exclusive), got {v}")
    return v


def iso_day(t_ns: int) -> str:
    return _dt.datetime.fromtimestamp(t_ns // 10**9, tz=_dt.timezone.utc).strftime("%Y-%m-%d")


def time_table_range_ns() -> tuple[int, int]:
    """UTC range the time scales serve (``interfaces.astro.timescales.utc_table_range_ns``)."""
    from interfaces.astro.timescales import utc_table_range_ns

    return utc_table_range_ns()


# ---------------------------------------------------------------------- sections
@sect
class Body(Section):
    """Cannonball properties of a spacecraft (initial mass, drag and SRP areas, coefficients)."""

    mass_kg: float = number(gt=0.0, le=1000.0)
    drag_area_m2: float = number(ge=0.0, le=100.0)
    cd: float = number(ge=0.0, le=10.0)
    srp_area_m2: float = number(ge=0.0, le=100.0)
    cr: float = number(ge=0.0, le=2.0)


@sect
class Elements(Section):
    """Osculating Keplerian elements (km, deg) of the target at separation."""

    a_km: float = number(gt=R_EARTH_KM, le=100_000.0)
    e: float = number(ge=0.0, lt=MAX_ECCENTRICITY)
    i_deg: float = number(ge=0.0, le=180.0)
    raan_deg: float = number(ge=-360.0, le=360.0)
    argp_deg: float = number(ge=-360.0, le=360.0)
    nu_deg: float = number(ge=-360.0, le=360.0)

    def _cross(self):
        perigee_alt_km = self.a_km * (1.0 - self.e) - R_EARTH_KM
        if perigee_alt_km < MIN_PERIGEE_ALT_KM:
            return "a_km", f"perigee altitude a(1-e) - {R_EARTH_KM} km must be >= {MIN_PERIGEE_ALT_KM:g} km, " \
                           f"got {perigee_alt_km:.1f} km"
        return None


@sect
class Target(Body):
    initial_elements: Elements = section(Elements)


@sect
class Separation(Section):
    """P-POD separation: change of the chaser's semi-major axis (km) and eccentricity."""

    delta_a_km: float = number(ge=-100.0, le=100.0)
    delta_e: float = number(ge=-MAX_ECCENTRICITY, le=MAX_ECCENTRICITY)


@sect
class Thruster(Section):
    thrust_n: float = number(gt=0.0, le=10.0)
    isp_s: float = number(gt=0.0, le=10_000.0)
    power_w: float = number(ge=0.0, le=10_000.0)
    total_impulse_n_s: float = number(gt=0.0, le=1e7)
    max_firing_s: float = number(gt=0.0, le=86_400.0)


@sect
class Battery(Section):
    capacity_wh: float = number(gt=0.0, le=1e5)
    initial_soc: float = number(ge=0.0, le=1.0)
    min_soc: float = number(ge=0.0, le=1.0)
    bus_load_w: float = number(ge=0.0, le=1e4)
    solar_power_sun_pointing_w: float = number(ge=0.0, le=1e4)
    solar_power_firing_w: float = number(ge=0.0, le=1e4)

    def _cross(self):
        if self.min_soc >= self.initial_soc:
            return "min_soc", f"must be below initial_soc ({self.initial_soc:g}), got {self.min_soc:g}"
        return None


@sect
class Chaser(Body):
    separation: Separation = section(Separation)
    thruster: Thruster = section(Thruster)
    battery: Battery = section(Battery)

    def _cross(self):
        G0_M_S2 = 9.80665  # interfaces.astro.constants.G0_M_S2 (standard gravity)
        propellant_kg = self.thruster.total_impulse_n_s / (self.thruster.isp_s * G0_M_S2)
        if propellant_kg >= self.mass_kg:
            return "thruster.total_impulse_n_s", (f"needs {propellant_kg:.4g} kg of propellant at isp_s "
                                                  f"{self.thruster.isp_s:g}, more than mass_kg {self.mass_kg:g}")
        return None


@sect
class Egm96Gravity(Section):
    """EGM96 spherical harmonics (ITRF), degree x order up to the shipped 36 x 36."""

    model: str = choice("egm96")
    degree: int = integer(ge=2, le=36)
    order: int = integer(ge=0, le=36)

    def _cross(self):
        if self.order > self.degree:
            return "order", f"must be <= degree ({self.degree}), got {self.order}"
        return None


@sect
class J2Gravity(Section):
    """Point mass + J2 about the GCRF z axis."""

    model: str = choice("j2")
    mu_m3_s2: float = number(gt=0.0, le=1e16)
    j2: float = number(ge=-1.0, le=1.0)
    re_m: float = number(gt=0.0, le=1e8)
    axis: str = choice("gcrf_z", default="gcrf_z")


@sect
class Drag(Section):
    """NRLMSISE-00 atmosphere with constant space weather."""

    model: str = choice("nrlmsise00")
    f107_sfu: float = number(ge=0.0, le=400.0)
    f107a_sfu: float = number(ge=0.0, le=400.0)
    ap: float = number(ge=0.0, le=400.0)
    ap_mode: str = choice("three_hourly", "daily")


@sect
class Srp(Section):
    """Cannonball solar radiation pressure with a conical Earth shadow (the model the sim has)."""

    p_1au_n_m2: float = number(gt=0.0, le=1e-3)
    shadow: str = choice("conical")


@sect
class ThirdBody(Section):
    sun: bool = boolean()
    moon: bool = boolean()


@sect
class EarthOrientation(Section):
    """Earth orientation data: ``none`` (UT1 = UTC, no polar motion; ~0.85 m/day along-track
    on this orbit) or ``iers`` (IERS finals2000A from the astropy-iers-data package)."""

    source: str = choice("none", "iers", default="none")


@sect
class ForceModel(Section):
    gravity: Egm96Gravity | J2Gravity = tagged("model", egm96=Egm96Gravity, j2=J2Gravity)
    drag: Drag | None = section(Drag, optional=True)
    srp: Srp | None = section(Srp, optional=True)
    third_body: ThirdBody = section(ThirdBody)
    earth_orientation: EarthOrientation | None = section(EarthOrientation, optional=True)


@sect
class Integrator(Section):
    """DOP853 tolerances: relative, and absolute on position (m)."""

    rtol: float = number(ge=1e-15, le=1e-6)
    atol_m: float = number(gt=0.0, le=10.0)


@sect
class Outage(Section):
    """A GNSS outage of one or both spacecraft, in days from the epoch."""

    start_days: float = number(ge=0.0, le=MAX_DURATION_DAYS)
    end_days: float = number(ge=0.0, le=MAX_DURATION_DAYS)
    spacecraft: str = choice("target", "chaser", "both")

    def _cross(self):
        if self.end_days <= self.start_days:
            return "end_days", f"must be > start_days ({self.start_days:g}), got {self.end_days:g}"
        return None


@sect
class Gnss(Section):
    rate_s: float = number(ge=1.0, le=86_400.0)
    sigma_pos_m: float = number(ge=0.0, le=1e5)
    sigma_vel_m_s: float = number(ge=0.0, le=1e3)
    outages: tuple[Outage, ...] = entries(Outage)


@sect
class TruthLog(Section):
    rate_s: float = number(ge=1.0, le=86_400.0)


@sect
class Station(Section):
    """A ground station: WGS84 geodetic position and elevation mask."""

    name: str = text(pattern=NAME_RE, doc="a name (letters, digits, _ . -)")
    lat_deg: float = number(ge=-90.0, le=90.0)
    lon_deg: float = number(ge=-360.0, le=360.0)
    alt_km: float = number(ge=-0.5, le=10.0)
    min_elevation_deg: float = number(ge=0.0, lt=90.0)


@sect
class Contacts(Section):
    mode: str = choice("cadence", "stations")
    mean_interval_min: float = number(gt=0.0, le=14_400.0)
    jitter_min: float = number(ge=0.0, le=14_400.0, default=0.0)
    duration_min: float = number(gt=0.0, le=1440.0)
    stations: tuple[Station, ...] = entries(Station, max_len=100)

    def _cross(self):
        if self.mode == "stations" and not self.stations:
            return "stations", "mode is 'stations' but no station is given"
        if self.mode == "cadence" and 2.0 * self.jitter_min + self.duration_min > self.mean_interval_min:
            return "jitter_min", (f"2 x jitter_min + duration_min must be <= mean_interval_min "
                                  f"({self.mean_interval_min:g}) so contacts cannot overlap")
        return None


def _key_id_pattern() -> re.Pattern:
    from interfaces.uplink_frame import KEY_ID_LEN

    return re.compile(f"[!-~]{{1,{KEY_ID_LEN}}}")


@sect
class Uplink(Section):
    """Authenticated uplink: where the key comes from, its id, anti-replay window, max age."""

    key_env: str = text(pattern=ENV_VAR_RE, doc="an environment variable name")
    key_id: str = text(pattern=_key_id_pattern(), doc="1..16 printable ASCII characters (the frame's key id field)")
    key_file: str | None = text(max_len=4096, default=None)
    window: int = integer(ge=1, le=1_000_000, default=64)
    max_age_s: float | None = number(gt=0.0, le=30 * 86_400.0, default=None)


@sect
class Ground(Section):
    contacts: Contacts = section(Contacts)
    processing_latency_s: float = number(ge=0.0, le=86_400.0)
    uplink: Uplink = section(Uplink)


@sect
class Desired(Section):
    """Desired relative mean elements (the paper's Delta OE_des) and the e-vector phase."""

    delta_a_km: float = number(ge=-100.0, le=100.0)
    delta_e: float = number(ge=0.0, le=MAX_ECCENTRICITY)
    delta_i_deg: float = number(ge=-10.0, le=10.0)
    delta_raan_deg: float = number(ge=-10.0, le=10.0)
    delta_u_deg: float = number(ge=-360.0, le=360.0)
    e_direction_deg: float = number(ge=-360.0, le=360.0)
    cancel_j2_drift: bool = boolean(default=True)


@sect
class GuidanceSection(Section):
    """Guidance settings (``flight.guidance``): every key may be left out (the flight software's
    defaults apply; ``flight.guidance.config.GuidanceConfig``). The mapping view holds the
    keys given, so ``{**defaults, **section}`` gives the settings flown."""

    raan_phase_days: float | None = number(gt=0.0, le=MAX_DURATION_DAYS, default=None)
    max_hold_offset_km: float | None = number(gt=0.0, le=1000.0, default=None)
    approach_reserve_km: float | None = number(gt=0.0, le=1000.0, default=None)
    approach_days: float | None = number(gt=0.0, le=MAX_DURATION_DAYS, default=None)
    centring_days: float | None = number(gt=0.0, le=MAX_DURATION_DAYS, default=None)
    setup_lead_days: float | None = number(ge=0.0, le=MAX_DURATION_DAYS, default=None)
    setup_days: float | None = number(gt=0.0, le=MAX_DURATION_DAYS, default=None)
    setup_handover_days: float | None = number(ge=0.0, le=MAX_DURATION_DAYS, default=None)
    e_cor_mode: str | None = choice("pair", "paper", default=None)
    double_duty: bool | None = boolean(default=None)
    fix_raan_in_i_cor: bool | None = boolean(default=None)
    min_burn_s: int | None = integer(ge=1, le=900, default=None)
    da_tol_m: float | None = number(gt=0.0, le=1e5, default=None)
    i_tol_deg: float | None = number(gt=0.0, le=10.0, default=None)
    e_tol: float | None = number(gt=0.0, le=MAX_ECCENTRICITY, default=None)
    centre_tol_km: float | None = number(gt=0.0, le=1000.0, default=None)
    planning_lead_s: float | None = number(ge=0.0, le=3600.0, default=None)
    telemetry_interval_s: float | None = number(ge=60.0, le=86_400.0, default=None)


@sect
class KeepingSection(Section):
    """Ellipse keeping in circumnavigation (``flight.keeping``; the flight software's
    ``KeepingConfig`` holds the defaults of the keys left out)."""

    enabled: bool = boolean()
    min_rw_separation_km: float | None = number(ge=0.0, le=1000.0, default=None)
    deadband_margin_deg: float | None = number(ge=0.0, le=45.0, default=None)
    centre_tol_km: float | None = number(gt=0.0, le=1000.0, default=None)
    da_tol_m: float | None = number(gt=0.0, le=1e5, default=None)
    guard_min_range_km: float | None = number(ge=0.0, le=1000.0, default=None)
    guard_horizon_days: float | None = number(gt=0.0, le=10.0, default=None)
    avoid_drift_km_per_day: float | None = number(gt=0.0, le=1000.0, default=None)
    reset_vector: str | None = choice("i", "e", default=None)


@sect
class Flight(Section):
    commissioning_days: float = number(ge=0.0, le=MAX_DURATION_DAYS)
    circumnavigation_days: float = number(ge=0.0, le=MAX_DURATION_DAYS)
    desired: Desired = section(Desired)
    approach_distance_km: float = number(gt=0.0, le=1000.0)
    charging_orbits: float = number(ge=0.0, le=100.0)
    stale_data_limit_min: float = number(gt=0.0, le=MAX_DURATION_DAYS * 1440.0)
    guidance: GuidanceSection | None = section(GuidanceSection, optional=True)
    keeping: KeepingSection | None = section(KeepingSection, optional=True)


@sect
class ScenarioSection(Section):
    name: str = text(pattern=NAME_RE, doc="a name (letters, digits, _ . -; no path)")
    epoch_utc: str = utc_time()
    duration_days: float = number(ge=MIN_DURATION_DAYS, le=MAX_DURATION_DAYS)
    seed: int = integer(ge=0, le=2**64 - 1)

    def _cross(self):
        if ".." in self.name:
            return "name", f"must be a name, not a path, got {show(self.name)}"
        _, end = time_table_range_ns()
        if iso_to_ns(self.epoch_utc) + round(self.duration_days * NS_PER_DAY) >= end:
            return "duration_days", f"the run must end inside the time-scale tables (before {iso_day(end)})"
        return None

    @property
    def epoch_ns(self) -> int:
        return iso_to_ns(self.epoch_utc)


@sect
class MissionConfig(Section):
    """A whole mission scenario (``epg run``): both spacecraft, models, ground and flight."""

    scenario: ScenarioSection = section(ScenarioSection)
    target: Target = section(Target)
    chaser: Chaser = section(Chaser)
    force_model: ForceModel = section(ForceModel)
    integrator: Integrator = section(Integrator)
    gnss: Gnss = section(Gnss)
    truth_log: TruthLog = section(TruthLog)
    ground: Ground = section(Ground)
    flight: Flight = section(Flight)
    #: top-level sections owned by other modules (``interfaces.scenario.register_section``)
    extensions: Mapping = dataclasses.field(default_factory=lambda: FrozenMap({}))

    def _cross(self):
        el = self.target.initial_elements
        e = el.e + self.chaser.separation.delta_e
        if not 0.0 <= e < MAX_ECCENTRICITY:
            return "chaser.separation.delta_e", f"gives the chaser e = {e:g}, outside [0, {MAX_ECCENTRICITY:g})"
        perigee_alt_km = (el.a_km + self.chaser.separation.delta_a_km) * (1.0 - e) - R_EARTH_KM
        if perigee_alt_km < MIN_PERIGEE_ALT_KM:
            return "chaser.separation.delta_a_km", f"gives the chaser a perigee altitude of {perigee_alt_km:.1f} km"
        return None

    def __getitem__(self, key: str) -> Any:
        if isinstance(key, str) and key in self.extensions:
            return self.extensions[key]
        return Section.__getitem__(self, key)

    def __iter__(self):
        yield from (n for n in _names(type(self)) if n != "extensions")
        yield from self.extensions

    @property
    def name(self) -> str:
        return self.scenario.name

    @property
    def epoch_ns(self) -> int:
        return self.scenario.epoch_ns

    @property
    def end_ns(self) -> int:
        return self.epoch_ns + round(self.scenario.duration_days * NS_PER_DAY)

    @property
    def seed(self) -> int:
        return self.scenario.seed


@sect
class CaseSection(Section):
    name: str = text(pattern=NAME_RE, doc="a name (letters, digits, _ . -; no path)")
    epoch_utc: str = utc_time()

    @property
    def epoch_ns(self) -> int:
        return iso_to_ns(self.epoch_utc)


@sect
class Spacecraft(Body):
    """One spacecraft of a propagation case: osculating GCRF state at the epoch."""

    r_gcrf_m: tuple[float, float, float] = vec3()
    v_gcrf_m_s: tuple[float, float, float] = vec3()

    def _cross(self):
        r_km = math.sqrt(sum(x * x for x in self.r_gcrf_m)) / 1e3
        if not R_EARTH_KM + MIN_PERIGEE_ALT_KM <= r_km <= 100_000.0:
            return "r_gcrf_m", f"|r| must be {R_EARTH_KM + MIN_PERIGEE_ALT_KM:g} .. 100000 km, got {r_km:.1f} km"
        v = math.sqrt(sum(x * x for x in self.v_gcrf_m_s))
        if v > 12_000.0:
            return "v_gcrf_m_s", f"|v| must be <= 12000 m/s (bound to the Earth), got {v:.1f}"
        return None


@sect
class Output(Section):
    step_s: float = number(ge=1.0, le=86_400.0)


@sect
class CaseConfig(Section):
    """A single-spacecraft propagation case (``epg propagate``)."""

    case: CaseSection = section(CaseSection)
    spacecraft: Spacecraft = section(Spacecraft)
    force_model: ForceModel = section(ForceModel)
    integrator: Integrator = section(Integrator)
    output: Output = section(Output)

    @property
    def name(self) -> str:
        return self.case.name

    @property
    def epoch_ns(self) -> int:
        return self.case.epoch_ns


class FrozenMap(Mapping):
    """A read-only, hashable mapping (the extension sections)."""

    __slots__ = ("_d",)

    def __init__(self, d: Mapping) -> None:
        self._d = dict(d)

    def __getitem__(self, key):
        return self._d[key]

    def __iter__(self):
        return iter(self._d)

    def __len__(self) -> int:
        return len(self._d)

    def __hash__(self) -> int:
        return hash(tuple(sorted(self._d.items(), key=lambda kv: kv[0])))

    def __repr__(self) -> str:
        return f"FrozenMap({self._d!r})"
