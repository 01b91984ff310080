"""Replay of MCAP logs: republish on a bus at a chosen pace, or re-fly one component and compare.

Two uses, one reader (:func:`tools.runtime.mcap_io.iter_raw`, log-time order, ties in recorded order).
Log time is the simulated time a message was delivered (the grant that counts it), and the
recorder writes each grant after everything it counts, so this order is the run's causal
order: every message comes after the grant it answers and before the grant that delivers it
(its data time ``t_ns`` may be earlier: a GNSS fix is delivered at the next grant).

* :func:`republish` sends the recorded payloads, byte for byte, to a bus (zenoh in
  ``epg replay``) in that order, grants on ``epg/sim/clock`` included, so a live
  ``epg flight`` / ``epg ground`` or any subscriber can follow. Pacing: ``rate`` (multiple
  of real time, the only wall-clock reading here: a pacer in ``tools/``) or as fast as the
  bus takes it (zenoh publications are RELIABLE / BLOCK, so nothing is dropped).
* :func:`verify` builds a fresh component with :func:`tools.runtime.composition.build_participant`
  from the manifest's scenario, wraps it in a :class:`tools.runtime.node.ParticipantNode` over an
  in-memory bus and feeds it the recorded grants and the recorded payloads of its input
  topics. Before each grant every input message that grant counts is put on the bus; the
  node's count-bounded delivery then gives the component exactly what it saw in the run,
  in the same order. Every output (its output topics and ``epg/time/request/<name>``) is
  compared with the recording, field by field; the first difference (earliest simulated
  time) is reported.

Authenticated uplink: the frames are in the log, the key never is. When the manifest
carries ``uplink_key_fingerprint`` and the log holds uplink frames, the key must come from
``$EPG_UPLINK_KEY`` or the key file (:mod:`interfaces.keys`); without it, or with a key
whose fingerprint differs, :func:`verify` raises :class:`KeyUnavailable` (exit 2) rather
than reporting a bogus difference.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import pathlib
import re
import time
from collections import deque
from typing import Callable, Iterable, Iterator

from interfaces import codec, registry, topics
from interfaces.bus import InMemoryBus, key_matches
from interfaces.component import input_topics as component_input_topics
from interfaces.messages import TimeRequestMsg
from interfaces.timeutil import NS_PER_S, iso_to_ns, ns_to_iso

_OFFSET = re.compile(r"^\+\s*(\d+(?:\.\d*)?|\.\d+)\s*([dhms])$")
_UNIT_NS = {"d": 86_400 * NS_PER_S, "h": 3_600 * NS_PER_S, "m": 60 * NS_PER_S, "s": NS_PER_S}


class KeyUnavailable(RuntimeError):
    """The uplink key needed to re-verify the recorded frames is not available (or wrong)."""


class ComponentCrashed(RuntimeError):
    """The re-flown component raised an exception (a failed verification, exit 1)."""


class LogError(RuntimeError):
    """The log cannot be verified (no manifest, unreadable scenario, incomplete inputs)."""


# ------------------------------------------------------------------------------ time specs
def parse_time(spec: str | None, epoch_ns: int) -> int | None:
    """``--start``/``--end`` value -> UTC ns: ISO time (``2024-06-02T00:00:00Z``) or offset
    from the scenario epoch (``+2d``, ``+3h``, ``+30m``, ``+45s``, decimals allowed).

    Raises ValueError with a one-line reason.
    """
    if spec is None:
        return None
    s = spec.strip()
    m = _OFFSET.match(s)
    if m:
        return epoch_ns + round(float(m.group(1)) * _UNIT_NS[m.group(2)])
    try:
        return iso_to_ns(s)
    except ValueError as exc:
        raise ValueError(f"time {spec!r}: not an ISO UTC time (2024-06-02T00:00:00Z) or an offset "
                         f"like +2d, +3h, +30m, +45s ({exc})") from None


def log_epoch_ns(manifest: dict, first_ns: int | None) -> int:
    """Scenario epoch of a log: from the manifest, else its first message time."""
    if "epoch_ns" in manifest:
        return int(manifest["epoch_ns"])
    return int(first_ns or 0)


# ------------------------------------------------------------------------------ republish
@dataclasses.dataclass
class ReplayStats:
    messages: int = 0
    grants: int = 0
    first_ns: int | None = None
    last_ns: int | None = None
    wall_s: float = 0.0
    per_topic: dict = dataclasses.field(default_factory=dict)


def check_schemas(path: str, key_exprs: list[str] | None) -> None:
    """LogError naming every channel (of those matching ``key_exprs``) the log has in another
    schema version than this checkout (e.g. ``epg/sim/clock`` v1: logs before the grants named
    their participants): its payloads would not decode."""
    from tools.runtime.mcap_io import schema_mismatches

    bad = schema_mismatches(path, key_exprs)
    if bad:
        raise LogError(f"recorded with other message versions ({'; '.join(bad[:4])}"
                       f"{f'; {len(bad) - 4} more' if len(bad) > 4 else ''}): replay it with the checkout that "
                       f"recorded it (its manifest names the commit)")


def selected(path: str, key_exprs: list[str] | None = None, start_ns: int | None = None,
             end_ns: int | None = None) -> Iterator[tuple[str, bytes, int]]:
    """(topic, payload, log_time_ns) of the log in log-time order (the simulated time each message
    was delivered; ties in recorded order, which puts every grant after what it counts),
    restricted to topics matching any of ``key_exprs`` and to ``start_ns <= log time <= end_ns``."""
    from tools.runtime.mcap_io import is_message_topic, iter_raw

    check_schemas(path, key_exprs or None)
    # Time bounds are applied here, not passed to iter_raw (mcap 1.6 deprecates its
    # start_time/end_time arguments, and warnings are errors); the order makes "stop" cheap.
    cache: dict[str, bool] = {}
    for topic, payload, log_ns, _ in iter_raw(path):
        if start_ns is not None and log_ns < start_ns:
            continue
        if end_ns is not None and log_ns > end_ns:
            break
        keep = cache.get(topic)
        if keep is None:  # log-only channels (epg/_rejected) are not republished
            keep = cache[topic] = is_message_topic(topic) and (not key_exprs or any(key_matches(k, topic)
                                                                                   for k in key_exprs))
        if keep:
            yield topic, payload, log_ns


def republish(messages: Iterable[tuple[str, bytes, int]], publish: Callable[[str, bytes], None],
              rate: float | None = None, progress: Callable[[ReplayStats], None] | None = None,
              clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep) -> ReplayStats:
    """Publish every message in the given order; ``rate`` = simulated seconds per wall second
    (None = as fast as ``publish`` returns). Returns counts and wall time."""
    st = ReplayStats()
    wall0 = clock()
    for topic, payload, log_ns in messages:
        if st.first_ns is None:
            st.first_ns = log_ns
        if rate:
            due = wall0 + (log_ns - st.first_ns) / NS_PER_S / rate
            wait = due - clock()
            if wait > 0:
                sleep(wait)
        publish(topic, payload)
        st.messages += 1
        st.per_topic[topic] = st.per_topic.get(topic, 0) + 1
        st.last_ns = log_ns
        if topic == topics.CLOCK:
            st.grants += 1
            if progress:
                progress(st)
    st.wall_s = clock() - wall0
    return st


# ------------------------------------------------------------------------------ verify
@dataclasses.dataclass(frozen=True)
class Difference:
    """First difference between a recorded and a re-flown output."""

    topic: str
    t_ns: int
    seq: int
    field: str
    recorded: object
    new: object

    def describe(self) -> str:
        return (f"{self.topic} seq {self.seq} at {ns_to_iso(self.t_ns)}: field {self.field}: "
                f"recorded {self.recorded!r}, new {self.new!r}")


@dataclasses.dataclass
class VerifyResult:
    component: str
    grants: int
    inputs: int
    outputs_recorded: int
    outputs_new: int
    difference: Difference | None
    n_differences: int
    note: str | None = None

    @property
    def ok(self) -> bool:
        return self.difference is None


def output_topics(component) -> list[str]:
    """Concrete topics a component may publish on: its outputs (topics whose placeholder is a
    participant or source name narrowed to its own name) plus its time requests."""
    out = set()
    for cls in (*component.outputs, TimeRequestMsg):
        ts = registry.topics_of(cls)
        if "{source}" in cls.TOPIC or "{participant}" in cls.TOPIC:
            ts = [t for t in ts if t.split("/")[1] == component.name or t.rsplit("/", 1)[-1] == component.name]
        out.update(ts)
    return sorted(out)


def input_topics(component) -> list[str]:
    return component_input_topics(component)


def scenario_from_manifest(manifest: dict):
    """The run's scenario: the manifest's scenario text (command-line --days/--seed are
    written into it, so it is exactly the scenario that ran)."""
    from interfaces import scenario as scenario_mod

    if "scenario_text" not in manifest:
        raise LogError("the log has no manifest with scenario_text: cannot rebuild the component")
    try:
        return scenario_mod.parse(manifest["scenario_text"], manifest.get("scenario_path", "<manifest>"))
    except scenario_mod.ScenarioError as exc:
        raise LogError(f"manifest scenario: {exc}") from None


def check_uplink_key(manifest: dict, has_frames: bool, uplink: dict | None = None) -> str | None:
    """Make sure the key of the recording is at hand when its frames must be re-verified.

    ``uplink`` is the scenario's ``ground.uplink`` section (``key_env``, optional
    ``key_file``). Raises :class:`KeyUnavailable` when the manifest has a key fingerprint,
    the log has frames, and no key with that fingerprint is found in the environment
    variable or the key file. Never creates a key file. Returns a note for the user or None.
    """
    fp = manifest.get("uplink_key_fingerprint")
    if not has_frames:
        return None
    if not fp:
        return "the manifest has no uplink key fingerprint: the key is not checked"
    from interfaces import keys

    up = uplink or {}
    env_var = up.get("key_env", keys.DEFAULT_ENV_VAR)
    key_file = up.get("key_file")
    path = (keys.DEFAULT_KEY_FILE if key_file is None else pathlib.Path(key_file)).expanduser()
    if not os.environ.get(env_var) and not path.exists():
        raise KeyUnavailable(f"the recorded uplink frames need the recording's key (fingerprint {fp}), which is "
                             f"never in the log: set ${env_var} (hex) or provide the key file {path}")
    try:
        key = keys.load_uplink_key(env_var=env_var, key_file=key_file)
    except (OSError, ValueError) as exc:
        raise KeyUnavailable(f"uplink key unavailable: {exc}") from None
    if not keys.check_key_fingerprint(key, fp):
        raise KeyUnavailable(f"the supplied uplink key (fingerprint {keys.key_fingerprint(key)}) is not the "
                             f"recording's (fingerprint {fp}): set ${env_var} to the key of that run")
    return None


def _first_field_difference(rec: dict, new: dict, prefix: str = "") -> tuple[str, object, object] | None:
    for k in list(rec) + [k for k in new if k not in rec]:
        if k not in rec or k not in new:
            return prefix + k, rec.get(k, "<absent>"), new.get(k, "<absent>")
        a, b = rec[k], new[k]
        if isinstance(a, dict) and isinstance(b, dict):
            d = _first_field_difference(a, b, f"{prefix}{k}.")
            if d:
                return d
        elif isinstance(a, list) and isinstance(b, list):
            if len(a) != len(b):
                return f"{prefix}{k}", a, b
            for i, (x, y) in enumerate(zip(a, b)):
                if x != y or type(x) is not type(y):
                    return f"{prefix}{k}[{i}]", x, y
        elif a != b or type(a) is not type(b):
            return prefix + k, a, b
    return None


def _same_values(a: bytes, b: bytes) -> bool:
    """Equal field values (floats compared as numbers: ``1e-05`` and ``1e-5`` are one value)."""
    try:
        return json.loads(a) == json.loads(b)
    except ValueError:
        return False


def _compare_topic(topic: str, recorded: list[bytes], new: list[bytes]) -> tuple[Difference | None, int]:
    first = None
    n = 0
    for i in range(max(len(recorded), len(new))):
        r = recorded[i] if i < len(recorded) else None
        w = new[i] if i < len(new) else None
        if r == w:
            continue
        if r is not None and w is not None and _same_values(r, w):
            continue  # the same message written by another payload format (a golden log of format 1)
        n += 1
        if first is not None:
            continue
        if r is None or w is None:
            d = json.loads(r if r is not None else w)
            what = "<no message>"
            first = Difference(topic, d.get("t_ns", 0), i, "(message)",
                               what if r is None else _short(d), what if w is None else _short(d))
            continue
        dr, dw = json.loads(r), json.loads(w)
        fd = _first_field_difference(dr, dw) or ("(bytes)", r, w)
        first = Difference(topic, min(dr.get("t_ns", 0), dw.get("t_ns", 0)), i, *fd)
    return first, n


def _short(d: dict) -> str:
    text = json.dumps(d, separators=(",", ":"))
    return text if len(text) <= 160 else text[:157] + "..."


def verify(log_path: str, name: str, build: Callable | None = None) -> VerifyResult:
    """Re-fly component ``name`` against the recorded inputs and grants; compare its outputs.

    Parameters
    ----------
    log_path : str
        MCAP log written by ``epg run`` / ``epg record``.
    name : str
        ``flight`` or ``ground``.
    build : callable, optional
        ``build(name, scenario) -> component``; default :func:`tools.runtime.composition.build_participant`.
    """
    from tools.runtime import composition
    from tools.runtime.mcap_io import iter_raw, read_metadata, summary_counts
    from tools.runtime.node import ParticipantNode, ProtocolError

    manifest = read_metadata(log_path).get("manifest", {})
    sc = scenario_from_manifest(manifest)
    counts = summary_counts(log_path)
    has_frames = counts.get(topics.UPLINK, 0) > 0
    note = check_uplink_key(manifest, has_frames, sc.config.ground.uplink if sc.kind == "mission" else None)
    try:
        component = (build or composition.build_participant)(name, sc)
    except (OSError, ValueError) as exc:
        if "key" in str(exc).lower():
            raise KeyUnavailable(f"building {name}: {exc}") from None
        raise
    ins = input_topics(component)
    outs = output_topics(component)
    check_schemas(log_path, [topics.CLOCK, *ins, *outs])
    overlap = set(ins) & set(outs)
    if overlap:
        raise LogError(f"{name} both takes and gives {sorted(overlap)}: cannot separate recorded inputs")

    bus = InMemoryBus()
    node = ParticipantNode(component, bus)
    new_out: dict[str, list[bytes]] = {t: [] for t in outs}
    for t in outs:
        bus.subscribe(t, lambda topic, frame: new_out[topic].extend(codec.split_frame(frame)))
    rec_out: dict[str, list[bytes]] = {t: [] for t in outs}

    pending: dict[str, dict[int, bytes]] = {t: {} for t in ins}  # recorded, not yet on the bus
    released: dict[str, int] = {t: 0 for t in ins}               # next seq to put on the bus
    grants: deque = deque()
    n_grants = n_inputs = 0
    ins_set, outs_set = set(ins), set(outs)

    def drive(final: bool) -> None:
        nonlocal n_grants, n_inputs
        while grants:
            payload, grant = grants[0]
            if not final and not all(all(s in pending[t] for s in range(released[t], grant.published.get(t, 0)))
                                     for t in ins):
                return
            grants.popleft()
            for t in ins:
                stop = grant.published.get(t, 0)
                for s in range(released[t], stop):
                    if s not in pending[t]:
                        raise LogError(f"the log lacks {t} seq {s}, counted by grant {grant.step} at "
                                       f"{ns_to_iso(grant.t_ns)} (incomplete recording)")
                    bus.publish(t, pending[t].pop(s))
                    n_inputs += 1
                released[t] = max(released[t], stop)
            bus.publish(topics.CLOCK, payload)
            if not node.grants:
                continue  # a grant that does not name this participant (it wakes only when due)
            node.grants.popleft()
            try:
                node.handle_grant(grant)
            except ProtocolError as exc:
                raise LogError(f"re-flying {name} at grant {grant.step} ({ns_to_iso(grant.t_ns)}): {exc}") from None
            except Exception as exc:  # noqa: BLE001 - a crash of the new software is a failed verification
                raise ComponentCrashed(f"{name} raised {type(exc).__name__} at grant {grant.step} "
                                       f"({ns_to_iso(grant.t_ns)}): {exc}") from exc
            n_grants += 1

    for topic, payload, _, _ in iter_raw(log_path, [topics.CLOCK, *ins, *outs]):
        if topic == topics.CLOCK:
            grants.append((payload, codec.decode(topic, payload)[0]))
        elif topic in ins_set:
            seq = int(payload[7:payload.index(b",")])  # {"seq":N,...
            pending[topic][seq] = payload
        elif topic in outs_set:
            rec_out[topic].append(payload)
        drive(final=False)
    drive(final=True)

    # Recorded outputs in sequence order (log-time order may interleave buffered stamps).
    for t, lst in rec_out.items():
        lst.sort(key=lambda p: int(p[7:p.index(b",")]))
    first, total = None, 0
    for t in outs:
        d, n = _compare_topic(t, rec_out[t], new_out[t])
        total += n
        if d is not None and (first is None or (d.t_ns, d.topic) < (first.t_ns, first.topic)):
            first = d
    return VerifyResult(name, n_grants, n_inputs, sum(map(len, rec_out.values())),
                        sum(map(len, new_out.values())), first, total, note)


def fmt_rate(n: int, wall_s: float) -> str:
    return f"{n / wall_s:,.0f} msg/s" if wall_s > 0 and math.isfinite(wall_s) else "n/a"
