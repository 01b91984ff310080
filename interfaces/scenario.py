"""Scenario files: read a YAML scenario, resolve its ``base:``, validate it into the typed config.

A scenario is the single place for every number of a run (the paper's values, the model
settings, the seeds). :func:`load` (a file) and :func:`parse` (text) give a :class:`Scenario`
whose ``config`` is the typed, frozen configuration of ``interfaces.scenario_config`` (one
validator: each field carries its check); components receive that, never the YAML.
Any problem raises :class:`ScenarioError`, one line naming the file and the dotted key, e.g.
``scenarios/x.yaml: chaser.thruster.thrust_n: must be > 0, got -0.006``.

Input limits (hostile or broken files give one line, never a traceback): at most
``MAX_BYTES``; UTF-8; nesting at most ``MAX_DEPTH`` deep, lists and mappings of at most
``scenario_config.MAX_LIST`` entries, ``MAX_NODES`` values in all (checked on the event
stream, before anything is built); a key given twice in one mapping is an error (PyYAML would
let the last one win silently).

Inheritance: ``base: NAME`` loads the scenario NAME (a name, not a path: from the directory
of the file, else the shipped ``scenarios/``) and deep-merges this file over it: mappings
merge key by key, any other value (lists included) replaces the base's. Chains are allowed
(at most ``MAX_BASES``), cycles are refused. ``Scenario.text`` is then the fully resolved
scenario (as YAML): the run manifest stores it, and ``parse(text)`` gives the same config.

Top-level sections owned by another module (e.g. fault injection) plug in with
:func:`register_section`.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import pathlib
from typing import Any, Callable

import yaml

from interfaces import scenario_config as sc
from interfaces.scenario_config import CaseConfig, FrozenMap, Invalid, MissionConfig, one_line, show

__all__ = ["CaseConfig", "Invalid", "MissionConfig", "Scenario", "ScenarioError", "check_days", "check_seed",
           "default_path", "load", "merge", "parse", "register_section", "resolve"]

MAX_BYTES = 1 << 20      # 1 MiB: the default scenario is 5 KB
MAX_DEPTH = 20           # mappings/lists inside each other (the schema needs 4)
MAX_BASES = 8            # length of a base: chain
MAX_NODES = 20_000       # values in one file (ep_gemini.yaml has ~250)

_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_Dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


class ScenarioError(ValueError):
    """One-line, user-facing scenario problem."""


#: kind -> {top-level key: validator(raw value, dotted key) -> frozen value (raise Invalid)}
SECTIONS: dict[str, dict[str, Callable[[Any, str], Any]]] = {"mission": {}, "case": {}}


def register_section(name: str, validator: Callable[[Any, str], Any], kind: str = "mission") -> None:
    """Accept a top-level section ``name`` validated by ``validator(raw, key)``.

    The validator returns a frozen value (``cfg.extensions[name]``, also ``cfg[name]``) or
    raises ``interfaces.scenario_config.Invalid(dotted_key, message)``. A section left out of
    the file is absent from ``extensions``. Modules in ``interfaces/`` register at import;
    import them at the end of this file so every loader knows them.
    """
    if name in {f.name for f in dataclasses.fields(MissionConfig if kind == "mission" else CaseConfig)}:
        raise ValueError(f"{name}: already a section of the {kind} scenario")
    SECTIONS[kind][name] = validator


# ---------------------------------------------------------------------- reading YAML safely
def _scan(text: str, path: str) -> None:
    """Refuse, before anything is built, nesting deeper than MAX_DEPTH (libyaml's composer
    recurses in C: 50,000 levels crash it), lists or mappings longer than MAX_LIST and more
    than MAX_NODES values in all: a few kilobytes of bad input cost microseconds, not seconds."""
    stack: list[list] = []   # open collections: [is_mapping, dotted path, entries, next is a key, key]
    nodes = 0
    value_events = (yaml.ScalarEvent, yaml.AliasEvent, yaml.MappingStartEvent, yaml.SequenceStartEvent)
    for ev in yaml.parse(text, Loader=_Loader):
        if isinstance(ev, value_events):
            nodes += 1
            if nodes > MAX_NODES:
                raise ScenarioError(f"{path}: more than {MAX_NODES} values (a scenario has a few hundred)")
            where = ""
            if stack:
                top = stack[-1]
                if top[0] and top[3]:  # a mapping key
                    top[3] = False
                    top[2] += 1
                    top[4] = one_line(ev.value, 40) if isinstance(ev, yaml.ScalarEvent) else "?"
                    if top[2] > sc.MAX_LIST:
                        raise ScenarioError(f"{path}: {top[1] or 'top level'}: more than {sc.MAX_LIST} keys")
                    where = f"{top[1]}.{top[4]}" if top[1] else top[4]
                elif top[0]:           # a mapping value
                    top[3] = True
                    where = f"{top[1]}.{top[4]}" if top[1] else top[4]
                else:                  # a list entry
                    where = f"{top[1]}[{top[2]}]"
                    top[2] += 1
                    if top[2] > sc.MAX_LIST:
                        raise ScenarioError(f"{path}: {top[1] or 'top level'}: must have at most {sc.MAX_LIST} "
                                            f"entries")
            if isinstance(ev, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                if len(stack) >= MAX_DEPTH:
                    line = ev.start_mark.line + 1 if ev.start_mark else "?"
                    raise ScenarioError(f"{path}: nested deeper than {MAX_DEPTH} levels (line {line})")
                stack.append([isinstance(ev, yaml.MappingStartEvent), where, 0, True, None])
        elif isinstance(ev, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            stack.pop()


def _no_duplicate_keys(root: yaml.Node, path: str) -> None:
    """A key given twice in one mapping is an error naming the dotted key and both lines."""
    seen_nodes: set[int] = set()
    stack: list[tuple[yaml.Node, str]] = [(root, "")]
    while stack:
        node, where = stack.pop()
        if id(node) in seen_nodes:  # aliases share nodes: visit each once
            continue
        seen_nodes.add(id(node))
        if isinstance(node, yaml.MappingNode):
            keys: dict[tuple, int] = {}
            for k, v in node.value:
                if isinstance(k, yaml.ScalarNode):
                    if k.tag == "tag:yaml.org,2002:merge":
                        continue
                    sig = (k.tag, k.value)
                    dotted = f"{where}.{k.value}" if where else str(k.value)
                    if sig in keys:
                        raise ScenarioError(f"{path}: {one_line(dotted, 80)}: duplicate key (lines {keys[sig] + 1} "
                                            f"and {k.start_mark.line + 1})")
                    keys[sig] = k.start_mark.line
                    stack.append((v, dotted))
                else:
                    stack.append((v, where))
        elif isinstance(node, yaml.SequenceNode):
            for j, item in enumerate(node.value):
                stack.append((item, f"{where}[{j}]"))


def _yaml(text: str, path: str) -> Any:
    if len(text) > MAX_BYTES or len(text.encode("utf-8", "surrogatepass")) > MAX_BYTES:
        raise ScenarioError(f"{path}: larger than {MAX_BYTES // 1024} KiB (a scenario is a few KB)")
    try:
        _scan(text, path)
        loader = _Loader(text)
        try:
            node = loader.get_single_node()
            if node is None:
                return None
            _no_duplicate_keys(node, path)
            return loader.construct_document(node)
        finally:
            loader.dispose()
    except ScenarioError:
        raise
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = getattr(mark, "line", None)
        where = f" (line {line + 1})" if line is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        if "nesting depth" in str(problem):  # PyYAML >= 6.0.4 (libyaml's own limit) can refuse it first
            raise ScenarioError(f"{path}: nested deeper than {MAX_DEPTH} levels{where}") from None
        raise ScenarioError(f"{path}: not valid YAML{where}: {one_line(problem)}") from None
    except (ValueError, OverflowError, TypeError) as exc:  # e.g. a timestamp 2024-13-45, a 5000-digit int
        raise ScenarioError(f"{path}: not valid YAML: {one_line(str(exc))}") from None


def _read(path: pathlib.Path, shown: str) -> str:
    """File text: a regular file, at most MAX_BYTES, UTF-8."""
    try:
        if not path.is_file():
            raise ScenarioError(f"{shown}: {'is a directory' if path.is_dir() else 'not a regular file'}"
                                if path.exists() else f"{shown}: no such scenario file")
        with open(path, "rb") as fh:
            raw = fh.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(f"{shown}: cannot read scenario ({exc.strerror or exc})") from None
    if len(raw) > MAX_BYTES:
        raise ScenarioError(f"{shown}: larger than {MAX_BYTES // 1024} KiB (a scenario is a few KB)")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{shown}: not UTF-8 text (byte {exc.start})") from None


def read_yaml_file(path: pathlib.Path) -> tuple[str, Any]:
    """A YAML file of ours (a scenario, a fault profile): its text and its data, with the
    scenario's checks (regular file, size, UTF-8, duplicate keys, depth) and one-line
    :class:`ScenarioError` messages."""
    text = _read(path, str(path))
    return text, _yaml(text, str(path))


# ---------------------------------------------------------------------- inheritance
def merge(base: dict, over: dict) -> dict:
    """Deep merge: mappings key by key (``over`` wins), anything else (lists too) replaced."""
    out = dict(base)
    for k, v in over.items():
        out[k] = merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _resolve_base(data: dict, path: str, here: pathlib.Path | None, chain: tuple) -> tuple[dict, tuple]:
    """``data`` with its ``base:`` chain merged in; also the chain of base names."""
    name = data.get("base")
    data = {k: v for k, v in data.items() if k != "base"}
    if not isinstance(name, str) or not sc.NAME_RE.fullmatch(name) or ".." in name:
        raise ScenarioError(f"{path}: base: must be the name of a scenario (not a path), got {show(name)}")
    if len(chain) >= MAX_BASES:
        raise ScenarioError(f"{path}: base: more than {MAX_BASES} levels of base scenarios")
    stem = name[:-5] if name.endswith(".yaml") else name
    candidates = ([here / f"{stem}.yaml"] if here is not None else []) + [default_path().parent / f"{stem}.yaml"]
    found = next((p for p in candidates if p.is_file()), None)
    if found is None:
        raise ScenarioError(f"{path}: base: no scenario named {stem!r} (shipped ones: {_shipped()})")
    key = str(found.resolve())
    if key in chain:
        raise ScenarioError(f"{path}: base: {stem!r} inherits from itself")
    shown = str(found)
    base = _yaml(_read(found, shown), shown)
    if not isinstance(base, dict):
        raise ScenarioError(f"{shown}: must be a YAML mapping")
    names: tuple = (stem,)
    if "base" in base:
        base, more = _resolve_base(base, shown, found.parent, chain + (key,))
        names += more
    return merge(base, data), names


# ---------------------------------------------------------------------- the scenario
@dataclasses.dataclass(frozen=True)
class Scenario:
    """A validated scenario: typed ``config``, the resolved ``text`` (for the manifest), its path."""

    path: str
    text: str
    config: MissionConfig | CaseConfig
    kind: str  # "mission" | "case"
    _raw: dict = dataclasses.field(repr=False, compare=False, default_factory=dict)
    _notes: tuple = dataclasses.field(repr=False, compare=False, default=())  # how text was resolved

    @property
    def data(self) -> dict:
        """A plain-dict copy of the resolved scenario (for tools that print it; components take
        ``config``)."""
        return copy.deepcopy(self._raw)

    @property
    def name(self) -> str:
        return self.config.name

    @property
    def epoch_ns(self) -> int:
        return self.config.epoch_ns

    @property
    def seed(self) -> int:
        return self.config.seed

    @property
    def end_ns(self) -> int:
        return self.config.end_ns

    def with_overrides(self, *, days: float | None = None, seed: int | None = None) -> "Scenario":
        """A copy with the duration and/or seed replaced (command-line overrides, named in errors)."""
        if days is None and seed is None:
            return self
        check_days(days)
        check_seed(seed)
        raw = copy.deepcopy(self._raw)
        notes = []
        if days is not None:
            raw["scenario"]["duration_days"] = float(days)
            notes.append(f"--days {float(days)!r}")
        if seed is not None:
            raw["scenario"]["seed"] = int(seed)
            notes.append(f"--seed {int(seed)}")
        try:
            cfg = _build(raw, self.path, self.kind)
        except ScenarioError as exc:
            if days is not None and "scenario.duration_days" in str(exc):
                raise ScenarioError(f"--days: {str(exc).split('scenario.duration_days: ', 1)[1]}") from None
            raise
        notes = [*self._notes, *notes]
        return Scenario(self.path, _dump(raw, self.path, notes), cfg, self.kind, raw, tuple(notes))


_HEADER = "# resolved scenario: "


def check_days(days: float | None, name: str = "--days") -> None:
    """A command-line duration (days): finite, within the scenario's duration bounds."""
    if days is None:
        return
    if not (isinstance(days, (int, float)) and math.isfinite(days)):
        raise ScenarioError(f"{name}: must be a finite number of days, got {days}")
    if not sc.MIN_DURATION_DAYS <= days <= sc.MAX_DURATION_DAYS:
        raise ScenarioError(f"{name}: must be {sc.MIN_DURATION_DAYS:g} .. {sc.MAX_DURATION_DAYS:g} days, got {days:g}")


def check_seed(seed: int | None) -> None:
    if seed is None:
        return
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= 2**64 - 1:
        raise ScenarioError(f"--seed: must be an integer 0 .. 2**64-1, got {seed}")


def _dump(raw: dict, path: str, notes: list[str]) -> str:
    body = yaml.dump(raw, Dumper=_Dumper, sort_keys=False, default_flow_style=False, allow_unicode=False,
                     width=1 << 16)
    what = ", ".join([path, *notes])
    return (f"{_HEADER}{what}\n# (base scenarios and command-line values applied: this text alone is the run's "
            f"configuration)\n{body}")


def _build(data: dict, path: str, kind: str) -> MissionConfig | CaseConfig:
    own = SECTIONS[kind]
    plain = {k: v for k, v in data.items() if k not in own}
    try:
        cfg = sc.build(CaseConfig if kind == "case" else MissionConfig, plain)
        if own:
            ext = {k: own[k](data[k], k) for k in own if k in data}
            cfg = dataclasses.replace(cfg, extensions=FrozenMap(ext))
    except Invalid as exc:
        raise ScenarioError(f"{path}: {exc.key}: {exc.message}") from None
    return cfg


def parse(text: str, path: str = "<string>", kind: str | None = None, *,
          here: pathlib.Path | None = None) -> Scenario:
    """Validate scenario text; raise ScenarioError (one line) on any problem.

    ``here``: directory where ``base:`` names are looked for first (the file's own).
    """
    if not isinstance(text, str):
        raise ScenarioError(f"{path}: scenario text must be str")
    data = _yaml(text, path)
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: must be a YAML mapping")
    notes: list[str] = []
    if "base" in data:
        data, names = _resolve_base(data, path, here, ())
        notes.append("base " + " <- ".join(names))
    found = "case" if "case" in data else "mission"
    if kind is None:
        kind = found
    elif kind != found and ("case" in data or "scenario" in data):
        what = {"case": "a single-spacecraft propagation case (run it with epg propagate)",
                "mission": "a mission scenario (run it with epg run)"}
        raise ScenarioError(f"{path}: this is {what[found]}, not {what[kind].split(' (')[0]}")
    cfg = _build(data, path, kind)
    out_text = _dump(data, path, notes) if notes else text
    return Scenario(path=str(path), text=out_text, config=cfg, kind=kind, _raw=data, _notes=tuple(notes))


def load(path: str | pathlib.Path, kind: str | None = None) -> Scenario:
    """Read and validate a scenario file; also checks the files it names exist (key file)."""
    p = pathlib.Path(path)
    s = parse(_read(p, str(path)), str(path), kind, here=p.parent)
    if s.kind == "mission":
        key_file = s.config.ground.uplink.key_file
        if key_file is not None:
            kp = pathlib.Path(key_file).expanduser()
            if not kp.is_file():
                why = "is a directory" if kp.is_dir() else "not a regular file" if kp.exists() else "no such file"
                raise ScenarioError(f"{path}: ground.uplink.key_file: {why}: {one_line(key_file, 300)}")
    return s


def default_path() -> pathlib.Path:
    """The default scenario shipped with the project (scenarios/ep_gemini.yaml)."""
    return pathlib.Path(__file__).resolve().parent.parent / "scenarios" / "ep_gemini.yaml"


def _shipped() -> str:
    return ", ".join(sorted(q.stem for q in default_path().parent.glob("*.yaml")))


def resolve(name_or_path: str | None) -> pathlib.Path:
    """A scenario argument: a name of a shipped scenario, or a path given as a path.

    A path contains a ``/`` or ends in ``.yaml``/``.yml`` and must be an existing file (a bare
    ``NAME.yaml`` not found here falls back to the shipped NAME). A name (letters, digits,
    ``_ . -``, no ``..``) is looked up in ``scenarios/`` only: it can never reach a file
    outside it.
    """
    if not name_or_path:
        return default_path()
    arg = str(name_or_path)
    shown = one_line(arg, 80)
    if "/" in arg or "\\" in arg or arg.endswith((".yaml", ".yml")):
        p = pathlib.Path(arg)
        if p.is_file():
            return p
        stem = arg[: arg.rfind(".")]
        if "/" not in arg and "\\" not in arg and sc.NAME_RE.fullmatch(stem) and ".." not in stem:
            shipped = default_path().parent / f"{stem}.yaml"
            if shipped.is_file():
                return shipped
        why = "is a directory" if p.is_dir() else "not a regular file" if p.exists() else "no such scenario file"
        raise ScenarioError(f"{shown}: {why} (shipped ones: {_shipped()})")
    if not sc.NAME_RE.fullmatch(arg) or ".." in arg:
        raise ScenarioError(f"{shown}: not a scenario name (letters, digits, _ . -) nor a path to a .yaml file")
    shipped = default_path().parent / f"{arg}.yaml"
    if shipped.is_file():
        return shipped
    raise ScenarioError(f"{shown}: no such scenario file (shipped ones: {_shipped()})")


# Sections owned by other modules register here (``register_section``):

from interfaces import faults as _faults  # noqa: E402  (issue 11: faults:, dispersions:)

register_section("faults", _faults.validate_faults)
register_section("dispersions", _faults.validate_dispersions)
