"""Import guards: inside :func:`no_import` an import of the named modules raises, and one
that was caught and swallowed still fails the test.

The drawing tests run inside :func:`no_pyplot`: cnnav draws on Agg canvases of matplotlib's
object API and never imports ``matplotlib.pyplot``, which picks a global backend at import (a
GUI one on a desktop, with windows; an error on some headless servers) and keeps every figure
it makes alive until closed."""

from __future__ import annotations

import ast
import contextlib
import importlib.abc
import sys

PYPLOT = ("matplotlib.pyplot", "pylab")


def _within(name: str | None, names: tuple[str, ...]) -> bool:
    """Whether module ``name`` is one of ``names`` or a submodule of one."""
    return bool(name) and any(name == n or name.startswith(n + ".") for n in names)


class _Blocker(importlib.abc.MetaPathFinder):
    def __init__(self, blocked):
        self.blocked = blocked
        self.tried: list[str] = []

    def find_spec(self, name, path=None, target=None):
        if self.blocked(name):
            self.tried.append(name)
            raise ImportError(f"{name}: not to be imported here")
        return None


@contextlib.contextmanager
def no_import(*names: str):
    """Code inside must not import ``names`` (modules or packages: their submodules too),
    nor reach copies imported earlier in this process: they are taken out of
    ``sys.modules`` and of their parent packages meanwhile. Processes forked inside inherit
    the guard; an import that was caught and swallowed still fails at the exit."""

    def blocked(name: str | None) -> bool:
        return _within(name, names)

    modules = {k: sys.modules.pop(k) for k in list(sys.modules) if blocked(k)}
    attributes = {}
    for k in modules:
        parent, _, child = k.rpartition(".")
        if parent in sys.modules and child in vars(sys.modules[parent]):
            attributes[k] = vars(sys.modules[parent]).pop(child)
    blocker = _Blocker(blocked)
    sys.meta_path.insert(0, blocker)
    try:
        yield
    finally:
        sys.meta_path.remove(blocker)
        sys.modules.update(modules)
        for k, v in attributes.items():
            parent, _, child = k.rpartition(".")
            setattr(sys.modules[parent], child, v)
    assert not blocker.tried, f"imported {blocker.tried}"


def no_pyplot():
    """Drawing inside must not import pyplot (nor reach a copy imported earlier in this
    process). Processes forked inside inherit the guard."""
    return no_import(*PYPLOT)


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
        if any(_within(n, PYPLOT) for n in names):
            lines.append(node.lineno)
    return sorted(lines)
