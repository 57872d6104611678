"""A guard of the drawing tests: cnnav draws on Agg canvases of matplotlib's object API and
never imports ``matplotlib.pyplot``, which picks a global backend at import (a GUI one on a
desktop, with windows; an error on some headless servers) and keeps every figure it makes
alive until closed. Inside :func:`no_pyplot` an import of pyplot raises, and one that was
caught and swallowed still fails the test."""

from __future__ import annotations

import ast
import contextlib
import importlib.abc
import sys

PYPLOT = "matplotlib.pyplot"


def _is_pyplot(name: str | None) -> bool:
    return bool(name) and (name in (PYPLOT, "pylab") or name.startswith(PYPLOT + "."))


class _Blocker(importlib.abc.MetaPathFinder):
    def __init__(self):
        self.tried: list[str] = []

    def find_spec(self, name, path=None, target=None):
        if _is_pyplot(name):
            self.tried.append(name)
            raise ImportError(f"{name} imported while drawing")
        return None


@contextlib.contextmanager
def no_pyplot():
    """Drawing inside must not import pyplot (nor reach a copy imported earlier in this
    process: it is taken out of ``sys.modules`` and of the matplotlib package meanwhile).
    Processes forked inside inherit the guard."""
    import matplotlib

    module = sys.modules.pop(PYPLOT, None)
    attribute = matplotlib.__dict__.pop("pyplot", None)
    blocker = _Blocker()
    sys.meta_path.insert(0, blocker)
    try:
        yield
    finally:
        sys.meta_path.remove(blocker)
        if module is not None:
            sys.modules[PYPLOT] = module
        if attribute is not None:
            matplotlib.pyplot = attribute
    assert not blocker.tried, f"drawing imported {blocker.tried}"


def pyplot_imports(source: str) -> list[int]:
    """The lines of ``source`` that import pyplot (or pylab): ``import``, ``from ... import``
    and a module name given to ``importlib.import_module`` or ``__import__`` as a string."""
    lines = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            names = [node.value]
        else:
            continue
        if any(_is_pyplot(n) for n in names):
            lines.append(node.lineno)
    return sorted(lines)
