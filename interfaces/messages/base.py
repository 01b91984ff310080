"""Base machinery for message types: frozen, slotted dataclasses with a schema version.

Every message type is declared once with :func:`message`, which gives it its topic
template and schema version; :mod:`interfaces.registry` is built from the explicit tuple
``interfaces.messages.ALL_TYPES`` (no registration as a side effect of import). Field
names carry their unit (``_m``, ``_m_s``, ``_ns``, ``_rad``, ...) and vectors their frame
(``r_gcrf_m``). Every message's first field is ``t_ns``: its simulated time as UTC
nanoseconds since 1970-01-01 (POSIX time of a real mission epoch, never epoch 0).
"""
from __future__ import annotations

import dataclasses
from typing import Any, Callable, ClassVar, TypeVar

T = TypeVar("T")

Vec3 = tuple[float, float, float]


def field(doc: str, **kwargs: Any) -> Any:
    """A dataclass field with a one-line description (goes into the JSON Schema)."""
    return dataclasses.field(metadata={"doc": doc}, **kwargs)


def message(topic: str, version: int, doc: str | None = None) -> Callable[[type[T]], type[T]]:
    """Declare a message type: frozen slotted dataclass on ``topic`` (list it in ALL_TYPES).

    ``topic`` is a zenoh key expression; ``{name}`` placeholders are filled from the
    message field of that name (e.g. ``epg/sim/gnss/{spacecraft}``).
    """

    def wrap(cls: type[T]) -> type[T]:
        dc = dataclasses.dataclass(frozen=True, slots=True)(cls)
        names = [f.name for f in dataclasses.fields(dc)]
        if not names or names[0] != "t_ns":
            raise TypeError(f"{cls.__name__}: the first field must be t_ns")
        if "seq" in names or "pub_ns" in names:
            raise TypeError(f"{cls.__name__}: 'seq' and 'pub_ns' are envelope fields")
        dc.TOPIC = topic  # type: ignore[attr-defined]
        dc.SCHEMA_VERSION = version  # type: ignore[attr-defined]
        dc.DOC = doc or (cls.__doc__ or "").strip().splitlines()[0]  # type: ignore[attr-defined]
        return dc

    return wrap


class MessageType:
    """Typing helper: what every registered message class offers."""

    TOPIC: ClassVar[str]
    SCHEMA_VERSION: ClassVar[int]
    t_ns: int
