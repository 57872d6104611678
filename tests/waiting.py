"""Waiting on a condition in tests that watch another thread or process: poll it until it
holds or a deadline passes (generous deadlines: CI machines are loaded)."""

from __future__ import annotations

import time
from collections.abc import Callable


def until(cond: Callable[[], object], timeout: float = 3.0, interval: float = 0.02) -> bool:
    """Whether ``cond()`` holds within ``timeout`` seconds (polled every ``interval``)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(interval)
    return bool(cond())


def wait_for(cond: Callable[[], object], timeout: float = 60.0, what: str = "condition") -> None:
    """Return once ``cond()`` holds; AssertionError naming ``what`` after ``timeout`` [s]."""
    if not until(cond, timeout, 0.05):
        raise AssertionError(f"timed out waiting for {what}")
