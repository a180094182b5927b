"""Where an FMU input comes from: a number inside a blackboard value.

A source is a registered blackboard key, then a path into its message:
field names after ``.`` (or, in a mapping, its keys) and list or tuple
indices in ``[]``::

    input/spacemouse.sample.translation[0]     # the x axis of a latched device sample
    world/poses.poses.bottle.position[2]       # the height of a body
    plant/other.values.angle                   # another FMU's output
    agent/visibility/memo.values.cone_rad      # an agent's memo

:func:`parse` checks the whole path against the message type when the launch
file is loaded, so a typo is an error naming the field and the line, not a
surprise at tick 500. :func:`read` takes the number from a decoded message.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import msgspec
import msgspec.inspect as mi

from ardoise.bus import keys
from ardoise.errors import InvalidParameter

Segment = str | int

_SEGMENT = re.compile(r"\.([A-Za-z_][\w-]*)|\[(\d+)\]")
_NUMBER = (mi.FloatType, mi.IntType, mi.BoolType)


class SourceError(InvalidParameter):
    """A source that is not a number inside a blackboard value; the message says why."""


@dataclass(frozen=True)
class Source:
    key: str  # the blackboard key, e.g. "input/spacemouse"
    path: tuple[Segment, ...]  # e.g. ("sample", "translation", 0)
    text: str  # as written

    def __str__(self) -> str:
        return self.text


def _type_name(t: mi.Type) -> str:
    if isinstance(t, mi.StructType):
        return t.cls.__name__
    return type(t).__name__.removesuffix("Type").lower()


def _fields(t: mi.StructType) -> list[str]:
    return [f.name for f in t.fields if f.name != "tick"] + ["tick"]


def _walk(t: mi.Type, path: tuple[Segment, ...], done: str) -> None:
    """Check that ``path`` leads from a value of type ``t`` to a number."""
    if isinstance(t, mi.UnionType):
        options = [o for o in t.types if not isinstance(o, mi.NoneType)]
        errors = []
        for o in options:
            try:
                _walk(o, path, done)
                return
            except SourceError as exc:
                errors.append(str(exc))
        raise SourceError(errors[0] if len(errors) == 1 else "; or ".join(errors))
    if not path:
        if isinstance(t, _NUMBER):
            return
        raise SourceError(f"{done} is a {_type_name(t)}, not a number: go on into it (e.g. {done}{_hint(t)})")
    head, rest = path[0], path[1:]
    if isinstance(head, str):
        if isinstance(t, mi.StructType):
            for f in t.fields:
                if f.name == head:
                    _walk(f.type, rest, f"{done}.{head}")
                    return
            raise SourceError(f"{t.cls.__name__} has no field {head!r} (at {done}); its fields: {', '.join(_fields(t))}")
        if isinstance(t, mi.DictType) and isinstance(t.key_type, mi.StrType):
            _walk(t.value_type, rest, f"{done}.{head}")
            return
        raise SourceError(f"{done} is a {_type_name(t)}: expected an index [i], got .{head}")
    if isinstance(t, mi.TupleType):
        if head >= len(t.item_types):
            raise SourceError(f"{done} has {len(t.item_types)} items, index [{head}] is out of range")
        _walk(t.item_types[head], rest, f"{done}[{head}]")
        return
    if isinstance(t, (mi.ListType, mi.VarTupleType)):
        _walk(t.item_type, rest, f"{done}[{head}]")
        return
    raise SourceError(f"{done} is a {_type_name(t)}: cannot index it with [{head}]")


def _hint(t: mi.Type) -> str:
    if isinstance(t, mi.StructType):
        return f".{_fields(t)[0]}"
    if isinstance(t, mi.DictType):
        return ".<name>"
    return "[0]"


def parse(text: str) -> Source:
    """``"<key>.<path>"`` -> :class:`Source`; a :class:`SourceError` says what is wrong."""
    if not isinstance(text, str) or not text:
        raise SourceError(f"expected '<blackboard key>.<path to a number>', e.g. 'input/spacemouse.sample.translation[0]', got {text!r}")
    cut = min((i for i in (text.find("."), text.find("[")) if i >= 0), default=len(text))
    name, rest = text[:cut], text[cut:]
    try:
        key = keys.lookup(name)
    except KeyError as exc:
        raise SourceError(f"{exc.args[0]} (in {text!r})") from None
    if not key.blackboard:
        board = ", ".join([k.name for k in keys.KEYS if k.blackboard] + [f.pattern.format("<name>") for f in keys.FAMILIES if f.blackboard])
        raise SourceError(f"{name!r} is not a blackboard key (an FMU reads the tick's blackboard state): expected one of {board}")
    path: list[Segment] = []
    pos = 0
    for m in _SEGMENT.finditer(rest):
        if m.start() != pos:
            break
        path.append(m.group(1) if m.group(1) is not None else int(m.group(2)))
        pos = m.end()
    if pos != len(rest):
        raise SourceError(f"cannot read the path {rest!r} of {text!r} from {rest[pos:]!r}: expected .field or [index] items")
    if not path:
        raise SourceError(f"{text!r} names a whole {key.type.__name__}: add the path to a number in it, e.g. {name}{_hint(mi.type_info(key.type))}")
    _walk(mi.type_info(key.type), tuple(path), name)
    return Source(key=name, path=tuple(path), text=text)


def read(source: Source, msg: msgspec.Struct) -> float:
    """The number at ``source.path`` in ``msg``; a :class:`SourceError` if the value has no such item."""
    value: Any = msg
    done = source.key
    for seg in source.path:
        try:
            if isinstance(seg, int):
                value = value[seg]
                done += f"[{seg}]"
            elif isinstance(value, dict):
                if seg not in value:
                    raise SourceError(f"{done} has no {seg!r} in this value; it has: {', '.join(sorted(value)) or 'nothing'}")
                value = value[seg]
                done += f".{seg}"
            else:
                value = getattr(value, seg)
                done += f".{seg}"
        except (IndexError, AttributeError, TypeError):
            raise SourceError(f"{done} has no {seg if isinstance(seg, str) else f'[{seg}]'} in this value") from None
    if isinstance(value, bool):
        return 1.0 if value else 0.0
    if isinstance(value, (int, float)):
        return float(value)
    raise SourceError(f"{source.text} is not a number in this value (got {type(value).__name__})")
