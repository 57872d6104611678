"""Safe exits on a robot: SIGINT and SIGTERM stop the robot before anything else.

While a :class:`~cnnav.p3at.robot.P3atRobot` is open in the main thread, :class:`HaltOnSignal`
takes both signals (unless one is ignored): the handler first sends STOP, ENABLE 0 and CLOSE
(:meth:`~cnnav.p3at.link.P3atLink.halt`, which never waits on a send in progress), then does
what the signal did before: the handler that was installed (Python's Ctrl-C, or a command's
own, which records the signal and raises), and if that does not raise (SIGTERM's default, which
would kill the process with the robot still driving until its watchdog), raises
:class:`RobotInterrupted`. So the phase loop stops as interrupted, the run saves what was done
and marks itself interrupted, and the figures are drawn with the robot already stopped.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class RobotInterrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM (``signum``) stopped a robot run."""

    def __init__(self, signum: int = signal.SIGINT):
        super().__init__(signal.Signals(signum).name)
        self.signum = signal.Signals(signum)


class HaltOnSignal:
    """The handlers of SIGINT and SIGTERM while a robot is open (module docstring): ``halt``
    (no argument, never raises) runs first. :meth:`install` in the main thread (elsewhere it
    does nothing), :meth:`uninstall` puts the previous handlers back (if still ours).
    ``signum``: the first signal taken (None: none)."""

    def __init__(self, halt: Callable[[], None]):
        self.halt = halt
        self.signum: signal.Signals | None = None
        self._previous: dict[int, object] = {}

    def install(self) -> HaltOnSignal:
        if threading.current_thread() is not threading.main_thread():
            return self
        for s in STOP_SIGNALS:
            previous = signal.getsignal(s)
            if previous is signal.SIG_IGN or previous is None:
                continue  # ignored (or set outside Python): it stays so
            self._previous[s] = previous
            signal.signal(s, self._handler)
        return self

    def uninstall(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        for s, h in self._previous.items():
            if signal.getsignal(s) == self._handler:
                signal.signal(s, h)
        self._previous = {}

    def _handler(self, signum, frame) -> None:
        self.signum = self.signum or signal.Signals(signum)
        self.halt()
        previous = self._previous.get(signum)
        if callable(previous):
            previous(signum, frame)  # Python's Ctrl-C or a command's handler: raises
        raise RobotInterrupted(signum)
