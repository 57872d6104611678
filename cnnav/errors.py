"""User-facing errors: one line per problem, exit code 2, no traceback (the CLI prints them)."""

from __future__ import annotations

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
