"""Helpers of the tests that run the command line in this process: :func:`invoke` (typer's
CliRunner, no traceback allowed) and :func:`tree` (what a directory holds, to tell that a
command wrote nothing)."""

from __future__ import annotations

import os
from pathlib import Path

from typer.testing import CliRunner


def invoke(argv: list[str]):
    """``cnnav ARGV`` in this process; its result, after checking that no exception but
    the command's exit escaped and no traceback was printed."""
    from cnnav.cli import app

    res = CliRunner().invoke(app, argv)
    assert "Traceback" not in res.output and (
        res.exception is None or isinstance(res.exception, SystemExit)), res.exception
    return res


def tree(root: Path) -> dict[str, tuple]:
    """Every file and directory under ``root``: (size, mode, mtime) by relative path."""
    out = {}
    for dirpath, dirs, files in os.walk(root):
        for name in dirs + files:
            p = Path(dirpath) / name
            st = p.lstat()
            out[str(p.relative_to(root))] = (st.st_size, st.st_mode, st.st_mtime_ns)
    return out
