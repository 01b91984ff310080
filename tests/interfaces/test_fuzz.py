"""Fuzzing the three parsers that take outside input (issue 9, item 5), with hypothesis.

Property, for every input: the parser either gives a valid result or raises its one clean,
documented rejection (the scenario loader ``ScenarioError``; the codec ``ValueError``, as its
``decode`` documents; the uplink frame ``FrameError``, and the flight verifier a rejection
reason), never any other exception, never a hang (a per-input deadline).

Budget: a few thousand inputs in all, well under 20 s on the 2-core CI machine. The example
counts are per test (``EXAMPLES``); the totals tried are printed (``pytest -s``).
"""
import copy
import dataclasses
import datetime
import json
import math
import pathlib
import typing

import pytest
import yaml

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from interfaces import codec, registry  # noqa: E402
from interfaces import scenario as sc  # noqa: E402
from interfaces import uplink_frame as uf  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]
DEFAULT_TEXT = (ROOT / "scenarios" / "ep_gemini.yaml").read_text()
DEFAULT_RAW = sc.parse(DEFAULT_TEXT).data
DEFAULT_CONFIG = sc.parse(DEFAULT_TEXT).config
DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)

FUZZ = settings(max_examples=400, deadline=datetime.timedelta(seconds=5), database=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
TRIED: dict[str, int] = {}


def _count(name: str) -> None:
    TRIED[name] = TRIED.get(name, 0) + 1


@pytest.fixture(scope="module", autouse=True)
def report_counts():
    yield
    print(f"\nfuzz inputs tried: {sum(TRIED.values())} ({', '.join(f'{k} {v}' for k, v in sorted(TRIED.items()))})")


# ---------------------------------------------------------------------- scenario loader
def _loads(text: str):
    """Parse; a valid scenario must be fully typed and reproducible from its text."""
    try:
        s = sc.parse(text, "fuzz.yaml")
    except sc.ScenarioError as exc:
        msg = str(exc)
        assert msg.startswith("fuzz.yaml: ") and "\n" not in msg
        return None
    assert sc.parse(s.text, "again.yaml").config == s.config
    return s


YAMLISH = st.lists(st.one_of(
    st.sampled_from(["scenario:", "name:", "a:", "- ", "  ", "    ", "\n", ": ", "[", "]", "{", "}", ", ", "&a ",
                     "*a", "!!str ", "!!binary ", "!!python/object ", "? ", "<<: ", "|", ">", "'", '"', "#", "---",
                     "...", "%YAML 1.1", "1e14", ".inf", "-.nan", "0x1F", "0o17", "2024-06-01T00:00:00Z",
                     "2024-13-45", "~", "null", "yes", "\t", "\x00", "\ufeff", "\u2028", "base: ep_gemini\n",
                     "base: ../x\n", "- - - - ", "[[[[", "]]]]"]),
    st.text(max_size=8)), max_size=60).map("".join)


@FUZZ
@given(YAMLISH)
def test_loader_on_yaml_like_text(text):
    _count("scenario text")
    _loads(text)


@FUZZ
@given(st.text(max_size=400))
def test_loader_on_random_text(text):
    _count("scenario text")
    _loads(text)


def _leaf_paths(node, path=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield path + (k,)
            yield from _leaf_paths(v, path + (k,))
    elif isinstance(node, list):
        for j, v in enumerate(node):
            yield path + (j,)
            yield from _leaf_paths(v, path + (j,))


PATHS = list(_leaf_paths(DEFAULT_RAW))
JSONISH = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
                       lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                                   max_size=4), max_leaves=6)


@st.composite
def mutated_scenarios(draw):
    raw = copy.deepcopy(DEFAULT_RAW)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(PATHS))
        node = raw
        try:
            for k in path[:-1]:
                node = node[k]
            op = draw(st.sampled_from(["replace", "delete", "add"]))
            if op == "replace":
                node[path[-1]] = draw(JSONISH)
            elif op == "delete":
                del node[path[-1]]
            elif isinstance(node, dict):
                node[draw(st.text(max_size=10))] = draw(JSONISH)
            else:
                node.append(draw(JSONISH))
        except (KeyError, IndexError, TypeError):
            pass  # an earlier mutation removed the path
    return raw


@settings(FUZZ, max_examples=300)
@given(mutated_scenarios())
def test_loader_on_mutations_of_the_real_scenario(raw):
    _count("scenario mutation")
    s = _loads(yaml.dump(raw, Dumper=DUMPER, sort_keys=False))
    if s is not None:  # accepted: then every number in the typed config is finite
        _all_finite(s.config, "")


def _all_finite(config, dotted):
    for path, v in _leaves(config, dotted):
        assert not isinstance(v, float) or math.isfinite(v), path


def _leaves(value, dotted):
    """``(dotted path, value)`` of every leaf of a typed config (sections by key, tuples by index)."""
    from interfaces.scenario_config import Section
    if isinstance(value, Section):
        children = [(f"{dotted}.{key}", v) for key, v in value.items()]
    elif isinstance(value, tuple):
        children = [(f"{dotted}[{j}]", v) for j, v in enumerate(value)]
    else:
        return [(dotted, value)]
    return [leaf for path, v in children for leaf in _leaves(v, path)]


@settings(FUZZ, max_examples=300)
@given(st.lists(st.tuples(st.integers(0, len(DEFAULT_TEXT) - 1), st.integers(0, 2), st.characters()),
                min_size=1, max_size=6))
def test_loader_on_character_edits_of_the_real_file(edits):
    _count("scenario edit")
    text = DEFAULT_TEXT
    for pos, op, ch in edits:
        pos = min(pos, len(text))
        text = text[:pos] + (ch if op else "") + text[pos + (op != 1):]
    _loads(text)


# ---------------------------------------------------------------------- message codec
def _sample(cls):
    """A valid instance of a message type (placeholder fields get an allowed value)."""
    kw = {}
    for name, tp in typing.get_type_hints(cls).items():
        if name in ("TOPIC", "SCHEMA_VERSION"):
            continue
        if name in registry.PLACEHOLDER_VALUES:
            kw[name] = registry.PLACEHOLDER_VALUES[name][0]
        elif tp is int:
            kw[name] = 1717200000000000000 if name.endswith("_ns") else 3
        elif tp is float:
            kw[name] = 0.5
        elif tp is bool:
            kw[name] = True
        elif tp is str:
            kw[name] = "x"
        elif tp is dict:
            kw[name] = {"k": 1}
        elif tp == list[str]:
            kw[name] = ["flight"]
        else:
            kw[name] = (0.1, 0.2, 0.3)
    return cls(**kw)


TYPES = sorted(registry.all_types().values(), key=lambda c: c.__name__)
VALID = [(registry.topic_of(m), codec.encode(m, 7, m.t_ns)) for m in map(_sample, TYPES)]
TOPICS = [t for t, _ in VALID]


def _decodes(topic: str, payload: bytes) -> None:
    cls = registry.type_for_topic(topic)
    try:
        out = codec.decode(topic, payload)
    except ValueError:
        return  # the documented rejection
    msg, _seq, _pub_ns = out
    assert isinstance(msg, cls)


def test_every_sample_round_trips():
    for (topic, payload), cls in zip(VALID, TYPES):
        msg, seq, _ = codec.decode(topic, payload)
        assert isinstance(msg, cls) and seq == 7


@settings(FUZZ, max_examples=800)
@given(st.sampled_from(TOPICS), st.binary(max_size=300))
def test_codec_on_random_bytes(topic, payload):
    _count("codec bytes")
    _decodes(topic, payload)


def _edited(data: bytes, edits) -> bytes:
    """``data`` after the byte edits ``(pos, op, byte)`` in turn (pos taken modulo len + 1): op 0
    overwrites the byte at pos, op 1 inserts ``byte`` before it, op 2 deletes it (0 and 2 do nothing at the end)."""
    b = bytearray(data)
    for pos, op, byte in edits:
        pos %= len(b) + 1
        if op == 0 and pos < len(b):
            b[pos] = byte
        elif op == 1:
            b.insert(pos, byte)
        elif pos < len(b):
            del b[pos]
    return bytes(b)


@settings(FUZZ, max_examples=800)
@given(st.sampled_from(range(len(VALID))),
       st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 2), st.integers(0, 255)), min_size=1, max_size=6))
def test_codec_on_byte_edits_of_valid_payloads(k, edits):
    _count("codec edit")
    topic, payload = VALID[k]
    _decodes(topic, _edited(payload, edits))


@settings(FUZZ, max_examples=500)
@given(st.sampled_from(range(len(VALID))), st.data())
def test_codec_on_field_edits_of_valid_payloads(k, data):
    _count("codec field")
    topic, payload = VALID[k]
    d = json.loads(payload)
    key = data.draw(st.sampled_from(sorted(d) + ["extra"]))
    if data.draw(st.booleans()):
        d[key] = data.draw(JSONISH)
    else:
        d.pop(key, None)
    _decodes(topic, json.dumps(d, allow_nan=True).encode())


def test_codec_on_hostile_json():
    topic = TOPICS[0]
    for payload in (b"[" * 100_000 + b"]" * 100_000, b"[]", b"1", b"null", b'"x"', b"\xff\xfe", b"{" * 50_000,
                    b'{"seq": 1}', b"NaN", b"{}" * 10):
        _decodes(topic, payload)


# ---------------------------------------------------------------------- uplink frames
KEY = bytes(range(32))
FRAME_PAYLOAD = uf.encode_payload({"schema": 1, **{sc_: {**{f: 0.5 for f in uf.ELEMENT_FIELDS[:-1]},
                                                          "sigma": {f: 0.1 for f in uf.SIGMA_FIELDS}}
                                                    for sc_ in ("target", "chaser")}})
FRAME = uf.pack_frame(KEY, "ground-key-1", 1, 1717200000000000000, FRAME_PAYLOAD)


def _verifier():
    from flight.telecommand import UplinkVerifier

    return UplinkVerifier(KEY, 64, 3600 * 10**9, key_id="ground-key-1")


def _frame_parses(frame: bytes) -> None:
    try:
        header, payload, mac, body = uf.parse_frame(frame)
    except uf.FrameError as exc:
        assert exc.reason in {"malformed", "too_short", "bad_magic", "bad_version", "bad_length"}
        return
    assert len(mac) == uf.MAC_LEN and body + mac == bytes(frame) and len(payload) == header.payload_len
    try:
        obj = uf.decode_payload(payload)
    except uf.FrameError as exc:
        assert exc.reason in {"bad_json", "missing_field", "bad_field", "non_finite"}
        return
    assert isinstance(obj, dict)


def test_the_genuine_frame_is_accepted():
    ok, reason, payload = _verifier().verify(FRAME, 1717200000000000000)
    assert ok and reason == "accepted" and payload["schema"] == 1


@settings(FUZZ, max_examples=800)
@given(st.binary(max_size=400))
def test_frame_parser_on_random_bytes(frame):
    _count("frame bytes")
    _frame_parses(frame)
    ok, reason, _ = _verifier().verify(frame, 1717200000000000000)
    assert not ok and reason


@settings(FUZZ, max_examples=800)
@given(st.lists(st.tuples(st.integers(0, len(FRAME) + 10), st.integers(0, 2), st.integers(0, 255)),
                min_size=1, max_size=4))
def test_frame_parser_on_edits_of_a_genuine_frame(edits):
    _count("frame edit")
    b = _edited(FRAME, edits)
    _frame_parses(b)
    ok, reason, _ = _verifier().verify(b, 1717200000000000000)
    assert ok == (b == FRAME) and reason


@settings(FUZZ, max_examples=500)
@given(st.one_of(st.binary(max_size=300), JSONISH.map(lambda v: json.dumps(v, allow_nan=True).encode()),
                 st.just(FRAME_PAYLOAD)))
def test_payload_with_a_valid_mac_is_judged_by_its_content(payload):
    """A frame with a correct MAC around any payload: the payload decoder is the last line."""
    _count("frame payload")
    frame = uf.pack_frame(KEY, "ground-key-1", 1, 1717200000000000000, payload[: uf.MAX_PAYLOAD_LEN])
    _frame_parses(frame)
    ok, reason, obj = _verifier().verify(frame, 1717200000000000000)
    assert reason and (not ok or isinstance(obj, dict))


def test_bounded_dataclass_fields_are_checked_by_the_fuzzed_loader():
    """Sanity: the mutation fuzzer reaches the typed config (it accepts the unmutated data)."""
    assert _loads(yaml.dump(DEFAULT_RAW, Dumper=DUMPER, sort_keys=False)).config == DEFAULT_CONFIG
    assert dataclasses.is_dataclass(DEFAULT_CONFIG)
