"""The one registry of message types: topic templates, schema versions, JSON Schemas.

Topics are zenoh key expressions. A template such as ``epg/sim/gnss/{spacecraft}`` is
filled from the message's own field, so a topic is always derived from a message, never
typed by hand. :func:`schema_json` generates the JSON Schema (draft 2020-12) that MCAP
channels carry, so Foxglove and any other reader can decode the log.
"""
from __future__ import annotations

import dataclasses
import json
import re
import typing
from functools import lru_cache

from interfaces.messages import ALL_TYPES

_PLACEHOLDER = re.compile(r"\{(\w+)\}")

#: Values a topic placeholder may take (checked at publish time).
PLACEHOLDER_VALUES = {
    "spacecraft": ("target", "chaser"),
    "participant": ("flight", "ground"),
    "source": ("sim", "flight", "ground"),
}


def _topic_pattern(cls: type) -> re.Pattern:
    escaped = re.escape(cls.TOPIC).replace(r"\{", "{").replace(r"\}", "}")
    return re.compile("^" + _PLACEHOLDER.sub(r"(?P<\1>[A-Za-z0-9_]+)", escaped) + "$")


def _by_name(types: tuple[type, ...]) -> dict[str, type]:
    names = [cls.__name__ for cls in types]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise TypeError(f"message types declared twice: {', '.join(twice)}")
    return dict(sorted(zip(names, types)))


_BY_NAME: dict[str, type] = _by_name(ALL_TYPES)
_TEMPLATES: list[tuple[re.Pattern, type]] = [(_topic_pattern(cls), cls) for cls in ALL_TYPES]


def all_types() -> dict[str, type]:
    """Every message type by class name (from ``interfaces.messages.ALL_TYPES``)."""
    return dict(_BY_NAME)


@lru_cache(maxsize=None)
def _template(cls: type) -> tuple[str, str | None]:
    """(topic template, the one placeholder's field name or None)."""
    keys = _PLACEHOLDER.findall(cls.TOPIC)
    if len(keys) > 1:
        raise TypeError(f"{cls.__name__}: a topic has at most one placeholder")
    return cls.TOPIC, (keys[0] if keys else None)


@lru_cache(maxsize=1024)
def _filled(cls: type, value: str) -> str:
    template, key = _template(cls)
    return template.replace("{" + key + "}", value)


def topic_of(msg) -> str:
    """The concrete topic of a message instance (template placeholders filled)."""
    cls = type(msg)
    template, key = _template(cls)
    if key is None:
        return template
    return _filled(cls, str(getattr(msg, key)))


def topics_of(cls: type) -> list[str]:
    """Every concrete topic a message type can appear on."""
    keys = _PLACEHOLDER.findall(cls.TOPIC)
    if not keys:
        return [cls.TOPIC]
    (key,) = keys
    return [cls.TOPIC.replace("{" + key + "}", v) for v in PLACEHOLDER_VALUES[key]]


def all_topics() -> list[str]:
    return sorted(t for cls in all_types().values() for t in topics_of(cls))


@lru_cache(maxsize=None)
def type_for_topic(topic: str) -> type:
    for pattern, cls in _TEMPLATES:
        if pattern.match(topic):
            return cls
    raise KeyError(f"no message type is registered for topic {topic!r}")


def schema_name(cls: type) -> str:
    return f"epg.{cls.__name__.removesuffix('Msg')}.v{cls.SCHEMA_VERSION}"


def _json_type(tp) -> dict:
    origin = typing.get_origin(tp)
    if tp is int:
        return {"type": "integer"}
    if tp is float:
        return {"type": "number"}
    if tp is bool:
        return {"type": "boolean"}
    if tp is str:
        return {"type": "string"}
    if tp is dict:
        return {"type": "object", "additionalProperties": {"type": "integer"}}
    if tp is tuple:
        return {"type": "array", "items": {"type": "number"}}
    if origin is list:
        return {"type": "array", "items": _json_type(typing.get_args(tp)[0])}
    if origin is tuple:
        args = typing.get_args(tp)
        return {"type": "array", "items": _json_type(args[0]), "minItems": len(args), "maxItems": len(args)}
    raise TypeError(f"unsupported field type {tp!r}")


@lru_cache(maxsize=None)
def schema_json(cls: type) -> str:
    """JSON Schema of the encoded message (envelope fields seq and pub_ns included)."""
    hints = typing.get_type_hints(cls)
    props = {
        "seq": {"type": "integer", "description": "publisher's per-topic sequence number, from 0"},
        "pub_ns": {"type": "integer", "description": "simulated time of sending, UTC ns since 1970"},
    }
    for f in dataclasses.fields(cls):
        prop = _json_type(hints[f.name])
        prop["description"] = f.metadata.get("doc", "")
        props[f.name] = prop
    schema = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": schema_name(cls),
        "description": cls.DOC,
        "type": "object",
        "properties": props,
        "required": list(props),
        "additionalProperties": False,
    }
    return json.dumps(schema, indent=None, sort_keys=False)


def dictionary() -> dict:
    """Command / telemetry / event dictionary of the project (F Prime style)."""
    from interfaces import __version__

    return {
        "project_version": __version__,
        "messages": {
            schema_name(cls): {"topics": topics_of(cls), "doc": cls.DOC,
                               "fields": {f.name: f.metadata.get("doc", "") for f in dataclasses.fields(cls)}}
            for cls in all_types().values()
        },
    }
