"""Quantities: dataclass fields that carry their unit and description, and the flat view of
a record made of them.

A logged quantity is declared once, on the dataclass that owns it::

    rf: float = quantity("reward RF(t) after the action")
    moved_m: float = quantity("path length actually driven", "m")
    sn: tuple[float, ...] = quantity("sensing-neuron output of cell {item}", "state",
                                     key="sn_{item}", items=STIMULUS_NAMES)

(``dataclasses.field(metadata={"doc": ..., "unit": ..., ...})``). :func:`flat_quantities`
walks a record class (nested dataclasses included) and returns one :class:`FlatQuantity` per
scalar or array, with its flat key, JSON type, description and whether it may be None; the
MCAP log derives its ``/metrics`` schema and messages from it. A field declared with
:func:`unlogged` is part of the record but not of the flat view; a field with neither is an
error (so a new field cannot be forgotten silently).

Metadata keys: ``doc`` (description; ``{item}`` is replaced by the element name),
``unit`` (appended as ``[unit]``), ``key`` (flat key, default the field name; ``{item}``
for elements), ``items`` (names of the elements of a fixed-length tuple: one flat quantity
each), ``log`` (False: not in the flat view). JSON types come from the annotations: bool,
int, float, str, a tuple without ``items`` (an array), ``X | None`` (optional), a dataclass
(its fields, inline).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass
from typing import Any


def quantity(doc: str, unit: str = "", *, key: str | None = None,
             items: tuple[str, ...] | None = None, default: Any = dataclasses.MISSING) -> Any:
    """A dataclass field with its description, unit, flat key and element names."""
    return dataclasses.field(default=default,
                             metadata={"doc": doc, "unit": unit, "key": key, "items": items})


def unlogged(doc: str) -> Any:
    """A dataclass field that is part of the record but not of its flat (logged) view."""
    return dataclasses.field(metadata={"doc": doc, "log": False})


_JSON_TYPES: tuple[tuple[type, str], ...] = (
    (bool, "boolean"),  # before int: bool is an int
    (int, "integer"),
    (float, "number"),
    (str, "string"),
)


@dataclass(frozen=True, slots=True)
class FlatQuantity:
    """One flat key of a record.

    ``path``: attribute names from the record to the value; ``index``: the element of that
    value (fields with ``items``), else None; ``kind``: JSON type (boolean, integer, number,
    string, array); ``item_kind``: JSON type of an array's elements; ``optional``: the value
    may be None (then it is left out of a message).
    """

    key: str
    kind: str
    description: str
    optional: bool
    path: tuple[str, ...]
    index: int | None = None
    item_kind: str | None = None


def _json_type(tp: Any, where: str) -> str:
    for py, name in _JSON_TYPES:
        if tp is py:
            return name
    raise TypeError(f"{where}: no JSON type for {tp!r}")


def _unoptional(tp: Any) -> tuple[Any, bool]:
    """``X | None`` -> (X, True); anything else -> (tp, False)."""
    if isinstance(tp, types.UnionType) or typing.get_origin(tp) is typing.Union:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(tp)) == 2:
            return args[0], True
    return tp, False


def _element_type(tp: Any, where: str) -> Any:
    if typing.get_origin(tp) is tuple:
        args = [a for a in typing.get_args(tp) if a is not Ellipsis]
        if args and all(a is args[0] for a in args):
            return args[0]
    raise TypeError(f"{where}: {tp!r} is not a tuple of one element type")


def flat_quantities(cls: type, path: tuple[str, ...] = ()) -> tuple[FlatQuantity, ...]:
    """The flat view of the dataclass ``cls``, in field order (nested dataclasses inline)."""
    hints = typing.get_type_hints(cls)
    out: list[FlatQuantity] = []
    for f in dataclasses.fields(cls):
        where = f"{cls.__name__}.{f.name}"
        meta = f.metadata
        if "doc" not in meta:
            raise TypeError(f"{where}: declare it with quantity(...) or unlogged(...)")
        if meta.get("log", True) is False:
            continue
        tp, optional = _unoptional(hints[f.name])
        fpath = (*path, f.name)
        if dataclasses.is_dataclass(tp):
            if optional:
                raise TypeError(f"{where}: an optional record cannot be flattened")
            out.extend(flat_quantities(tp, fpath))
            continue
        desc = meta["doc"] + (f" [{meta['unit']}]" if meta["unit"] else "")
        key = meta["key"] or f.name
        if meta["items"] is not None:
            kind = _json_type(_element_type(tp, where), where)
            out.extend(
                FlatQuantity(key.format(item=item), kind, desc.format(item=item), optional,
                             fpath, i)
                for i, item in enumerate(meta["items"])
            )
        elif typing.get_origin(tp) is tuple:
            out.append(FlatQuantity(key, "array", desc, optional, fpath,
                                    item_kind=_json_type(_element_type(tp, where), where)))
        else:
            out.append(FlatQuantity(key, _json_type(tp, where), desc, optional, fpath))
    return tuple(out)


def counted(n: int, noun: str, plural: str | None = None) -> str:
    """``n`` and the noun, singular for one: ``1 target``, ``2 targets``, ``0 targets``."""
    return f"{n} {noun if n == 1 else plural or noun + 's'}"
