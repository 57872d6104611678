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


class ConfigError(CnnavError):
    """A config, arena or model file (or a --set override) is invalid."""


def located(source: str | Path | None, key: str | None, message: str) -> str:
    """Format one problem as ``FILE: key.path: message`` (parts that are unknown are left out)."""
    parts = [str(source)] if source else []
    if key:
        parts.append(key)
    parts.append(message)
    return ": ".join(parts)


def pydantic_problems(exc, source: str | Path | None) -> list[str]:
    """Turn a pydantic ``ValidationError`` into ``FILE: key.path: message`` lines."""
    lines = []
    for err in exc.errors():
        key = ".".join(str(p) for p in err.get("loc", ())) or None
        msg = err.get("msg", "invalid")
        if err.get("type") == "extra_forbidden":
            msg = "unknown key"
        elif err.get("type") == "missing":
            msg = "required key is missing"
        inp = err.get("input")
        if err.get("type") not in ("extra_forbidden", "missing") and not isinstance(inp, dict | list):
            msg = f"{msg} (got {inp!r})"
        lines.append(located(source, key, msg))
    return lines
