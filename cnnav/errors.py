"""User-facing errors: one line per problem, exit code 2, no traceback (the CLI prints them)."""

from __future__ import annotations

import types
import typing
from pathlib import Path


class CnnavError(Exception):
    """An error caused by the user's input (file, key, argument), reported without a traceback.

    ``problems`` holds one message per problem; ``str()`` joins them one per line.
    """

    exit_code = 2

    def __init__(self, *problems: str):
        self.problems = [p for p in problems if p] or ["unknown error"]
        super().__init__("\n".join(self.problems))

    def __reduce__(self):
        """Pickled with its problems (an error raised in another process arrives whole)."""
        return type(self), tuple(self.problems)


class ConfigError(CnnavError):
    """A config, arena or model file (or a --set override) is invalid."""


def located(source: str | Path | None, key: str | None, message: str) -> str:
    """Format one problem as ``FILE: key.path: message`` (parts that are unknown are left out)."""
    parts = [str(source)] if source else []
    if key:
        parts.append(key)
    parts.append(message)
    return ": ".join(parts)


def error_key(loc) -> str | None:
    """A pydantic error location as dotted keys with bracketed list indices, e.g.
    ``targets[2].x`` or ``test.headings_deg[1]``; None for the top level."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or None


def validation_problems(exc) -> list[tuple[str | None, str]]:
    """A pydantic ``ValidationError`` as (key, message) pairs, one per error: the key as
    :func:`error_key`, the message with the rejected value (``(got -1)``) when it is a scalar."""
    out = []
    for err in exc.errors():
        kind = err.get("type")
        msg = err.get("msg", "invalid")
        if kind == "extra_forbidden":
            msg = "unknown key"
        elif kind == "missing":
            msg = "required key is missing"
        elif kind == "value_error":
            msg = msg.removeprefix("Value error, ")
        elif not isinstance(err.get("input"), dict | list):
            msg = f"{msg} (got {err.get('input')!r})"
        out.append((error_key(err.get("loc", ())), msg))
    return out


def pydantic_problems(exc, source: str | Path | None) -> list[str]:
    """A pydantic ``ValidationError`` as ``FILE: key: message`` lines (see
    :func:`validation_problems`); the one formatter of config, arena and model files."""
    return [located(source, key, msg) for key, msg in validation_problems(exc)]


class Invalid(Exception):
    """Data a model refused (:func:`validate_model`): ``problems`` as (key, message) pairs."""

    def __init__(self, problems: list[tuple[str | None, str]]):
        super().__init__("; ".join(f"{k}: {m}" if k else m for k, m in problems))
        self.problems = problems

    def located(self, source: str | Path | None) -> list[str]:
        """The problems as ``SOURCE: key: message`` lines."""
        return [located(source, key, msg) for key, msg in self.problems]


def validate_model(model, data):
    """``model.model_validate(data)`` (a pydantic model), where a boolean is also refused as
    a number and anything but a boolean as a boolean (:func:`boolean_problems`: pydantic
    reads ``max_actions: true`` as 1 and ``monotone: 1`` as true); raises :class:`Invalid`
    with every problem, one per key."""
    from pydantic import ValidationError

    bools = boolean_problems(model, data)
    try:
        obj = model.model_validate(data)
    except ValidationError as exc:
        keys = {key for key, _ in bools}

        def covered(k) -> bool:
            """A problem of a boolean's key, or of a model around it (its validator saw the
            boolean read as a number: ``rear_x_m: true`` is not "behind front_x_m")."""
            return any(b == k or (b is not None and (k is None or b.startswith(k + ".")))
                       for b in keys)

        raise Invalid(bools + [(k, m) for k, m in validation_problems(exc) if not covered(k)]
                      ) from None
    if bools:
        raise Invalid(bools)
    return obj


def _join(key: str | None, name: str) -> str:
    return name if key is None else f"{key}.{name}"


def boolean_problems(tp, value, key: str | None = None) -> list[tuple[str | None, str]]:
    """Where ``value`` (plain data: dicts, lists, scalars) gives a boolean for a number of
    the type ``tp`` (a pydantic model, or a field's annotation), or something else for a
    boolean; as (key, message) pairs, the keys as :func:`error_key` writes them. What else
    is wrong with it is pydantic's to say."""
    check = _checker(tp)
    return check(value, key) if check is not None else []


#: id(type) -> (the type, its checker): a type's checker is made once (the walk of a whole
#: config is then ~0.1 ms; by typing's introspection at each value it was ~3 ms)
_CHECKERS: dict[int, tuple] = {}

Checker = typing.Callable[[typing.Any, "str | None"], list]


def _checker(tp) -> Checker | None:
    """The function ``(value, key) -> problems`` of :func:`boolean_problems` for ``tp``;
    None where no value of that type can have one (text, choices)."""
    hit = _CHECKERS.get(id(tp))
    if hit is None or hit[0] is not tp:
        hit = _CHECKERS[id(tp)] = (tp, _make_checker(tp))
    return hit[1]


def _make_checker(tp) -> Checker | None:
    from pydantic import BaseModel

    while typing.get_origin(tp) is typing.Annotated:
        tp = typing.get_args(tp)[0]
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        fields = {name: c for name, f in tp.model_fields.items()
                  if (c := _checker(f.annotation)) is not None}
        if not fields:
            return None

        def model(value, key):
            if not isinstance(value, dict):
                return []
            return [p for name, v in value.items() if name in fields
                    for p in fields[name](v, _join(key, name))]

        return model
    if origin in (typing.Union, types.UnionType):
        arms = [a for a in args if a is not type(None)]
        if bool in arms:
            return None
        if len(arms) == 1:
            one = _checker(arms[0])
            return None if one is None else (lambda v, k: [] if v is None else one(v, k))
        kinds = {}  # a discriminated union of models (an arena's obstacles): by its type
        for a in arms:
            if isinstance(a, type) and issubclass(a, BaseModel) and "type" in a.model_fields:
                for t in typing.get_args(a.model_fields["type"].annotation):
                    kinds[t] = _checker(a)
        numbers = _checker(arms[0]) if arms[0] in (int, float) else None

        def union(value, key):
            if isinstance(value, dict):
                check = kinds.get(value.get("type"))
                return check(value, key) if check is not None else []
            return numbers(value, key) if numbers is not None else []

        return union
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            each = _checker(args[0])
            if each is None:
                return None
            return lambda v, k: [p for i, x in enumerate(v) for p in each(x, f"{k or ''}[{i}]")
                                 ] if isinstance(v, list | tuple) else []
        items = [_checker(a) for a in args]
        if not any(items):
            return None
        return lambda v, k: [p for i, (c, x) in enumerate(zip(items, v, strict=False)) if c
                             for p in c(x, f"{k or ''}[{i}]")] if isinstance(v, list | tuple) else []
    if origin is dict and len(args) == 2:
        each = _checker(args[1])
        if each is None:
            return None
        return lambda v, k: [p for name, x in v.items() for p in each(x, _join(k, str(name)))
                             ] if isinstance(v, dict) else []
    if tp in (int, float):
        kind = "an integer" if tp is int else "a number"
        return lambda v, k: [(k, f"Input should be {kind}, not a boolean (got {v!r})")
                             ] if isinstance(v, bool) else []
    if tp is bool:
        return lambda v, k: [] if isinstance(v, bool) else [
            (k, f"Input should be true or false (got {v!r})")]
    return None
