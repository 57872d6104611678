"""SIGINT and SIGTERM as one thing: a request to stop, what Ctrl-C is.

:func:`stop_signals` makes both raise :class:`Interrupted` (a KeyboardInterrupt that knows
its signal, so the exit code can be 128 + it: 130, 143) and records the first one received.
The ``cnnav`` command installs it before anything else (:mod:`cnnav.__main__`), so a signal
in its first or last instruction is a Ctrl-C, never the default death that leaves a run
directory half made. Code that takes a first signal to stop cleanly (a phase loop stops after
its current action: :mod:`cnnav.phases`) records it with :func:`note`, and
:func:`received` tells the command line which one it was. This module imports nothing but the
standard library: it is loaded before the command line's modules.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM reached the process (``signum``)."""

    def __init__(self, signum: int = signal.SIGINT):
        super().__init__(signal.Signals(signum).name)
        self.signum = signal.Signals(signum)


def signum_of(exc: BaseException) -> signal.Signals:
    """The signal of a KeyboardInterrupt: an :class:`Interrupted`'s, else SIGINT (Python's
    own Ctrl-C handler)."""
    return getattr(exc, "signum", signal.SIGINT)


class Handler:
    """The handler :func:`stop_signals` installs: records the first signal (``got``) and
    raises :class:`Interrupted`."""

    def __init__(self) -> None:
        self.got: dict[str, signal.Signals | None] = {"signal": None}

    def note(self, signum: int) -> None:
        self.got["signal"] = self.got["signal"] or signal.Signals(signum)

    def __call__(self, signum, frame):
        self.note(signum)
        raise Interrupted(signum)


@contextmanager
def stop_signals():
    """In the main thread: SIGINT and SIGTERM raise :class:`Interrupted`; the yielded dict's
    ``signal`` holds the first one received (also one that a phase loop took to stop after
    its action: :func:`note`). Nested, it shares the outer one's record. The previous
    handlers come back on exit. Elsewhere (another thread) it changes nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield {"signal": None}
        return
    current = signal.getsignal(signal.SIGTERM)
    handler = current if isinstance(current, Handler) else Handler()
    previous = {s: signal.signal(s, handler) for s in STOP_SIGNALS}
    try:
        yield handler.got
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def installed(signum: int) -> Handler | None:
    """The :class:`Handler` that takes ``signum`` now, if one does."""
    h = signal.getsignal(signum)
    return h if isinstance(h, Handler) else None


def note(handler, signum: int) -> None:
    """Record ``signum`` in ``handler`` if it is a :class:`Handler` (a handler that took the
    signal itself, to stop cleanly, tells the one it stands in for)."""
    if isinstance(handler, Handler):
        handler.note(signum)


def received() -> signal.Signals | None:
    """The first stop signal the installed :func:`stop_signals` recorded (None if none)."""
    h = installed(signal.SIGTERM)
    return h.got["signal"] if h is not None else None
