"""A sidecar: a forked process that does a job's side work on the spare core while the job's
loop runs on its own: it writes the run's MCAP log (:class:`SidecarLog`) and draws its
figures (:meth:`Sidecar.call`), with matplotlib imported there while the loop runs.

Why. A learning run's loop is one thread; on this project's 2-core machine the other core
idled. Writing the log in the loop (JSON encoding, zstd) cost ~45 us of an action's ~200
(0.6-0.7 s of a default run), importing matplotlib for the figures ~0.4 s in a fresh
process. The loop now only turns each record into a tuple of plain values
(:func:`cnnav.recording.mcap_log.log_row`, ~4 us) and pickles them a hundred at a time
(~2 us each); the sidecar writes the same messages, in the same order, with the same
:class:`~cnnav.recording.mcap_log.McapRecorder`. The checkpoints are not sent here: a killed
job's checkpoint must be final once the job is gone (``--resume`` reads it), and a sidecar
goes on with what it was sent (it once replaced ``model.json`` after the job's SIGKILL,
between two reads of a test).

How it ends. The sidecar ignores SIGINT and SIGTERM (a Ctrl-C reaches the whole process
group; the job decides how to stop) and serves requests until the end of its pipe, then
closes what it opened (a log gets its summary and footer) and leaves by ``os._exit``. So a
job that dies, SIGKILL included, still leaves a complete log of every row it had sent: at
most the last batch (100 actions or ``interval_s``, 0.5 s) is lost. A request that fails
there raises :class:`SidecarError` here, with the sidecar's traceback, or the CnnavError it
raised (e.g. a log file that already exists), or the OSError of a full disk (one line).

Only where it helps and is safe: :func:`start_sidecar` gives None without ``os.fork`` or
with one core. Use it for the simulator only: a forked process holds copies of every open
file descriptor until it ends, a robot's link included.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import signal
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection, Pipe
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

from cnnav.errors import CnnavError
from cnnav.jobs import common
from cnnav.records import StepRecord
from cnnav.runs import WRITE_ERRNOS

if TYPE_CHECKING:
    from cnnav.config import ExperimentConfig

_PIPE_BYTES = 1 << 20  # pipe buffer asked for (Linux; pipe-max-size is 1 MiB by default)


class SidecarError(RuntimeError):
    """A request failed in the sidecar (its traceback in the message), or the sidecar died."""


def start_sidecar(warm: Sequence[str] = (), cores: int | None = None) -> Sidecar | None:
    """A :class:`Sidecar` importing the modules ``warm`` while it is idle; None where there
    is no spare core (``cores``: the CPUs this process may use, default: asked) or no
    fork."""
    if not hasattr(os, "fork"):  # pragma: no cover - not POSIX
        return None
    if cores is None:
        cores = common.cores()
    return Sidecar(warm) if cores >= 2 else None


class Sidecar:
    """A forked helper process (see the module docstring). ``call(fn, *args)`` runs
    ``fn(*args)`` there and returns its result; ``new(fn, *args)`` keeps the object
    ``fn(*args)`` returns there and gives its handle, on which ``send(handle, method, *args)``
    calls a method without waiting and ``call_method`` waits. ``fn`` must be picklable (a
    module-level function); requests run in order. ``close()`` (or leaving a ``with`` block)
    ends it and waits for it."""

    def __init__(self, warm: Sequence[str] = ()):
        """``warm``: modules the sidecar imports first, in a thread beside the other requests
        (a log's); a :meth:`call` or :meth:`submit` waits for them."""
        down_r, down_w = Pipe(duplex=False)  # requests: here -> there
        up_r, up_w = Pipe(duplex=False)  # replies: there -> here
        for conn in (down_w, up_w):
            with contextlib.suppress(ImportError, AttributeError, OSError):  # not Linux, or a
                import fcntl  # lower limit: the default 64 KiB hold a batch of rows

                fcntl.fcntl(conn.fileno(), fcntl.F_SETPIPE_SZ, _PIPE_BYTES)
        # a Ctrl-C between the fork and the child's SIG_IGN would end the child: both block
        # the two signals across the fork (one that came meanwhile reaches this process after)
        stop = {signal.SIGINT, signal.SIGTERM}
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, stop)
        try:
            pid = os.fork()
        except BaseException:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
            raise
        if pid == 0:  # pragma: no cover - the child (its work is checked through the parent)
            code = 1
            try:
                for sig in stop:
                    signal.signal(sig, signal.SIG_IGN)
                signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
                down_w.close()
                up_r.close()
                code = _serve(down_r, up_w, tuple(warm))
            finally:
                os._exit(code)
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        down_r.close()
        up_w.close()
        self.pid = pid
        self._down, self._up = down_w, up_r
        self._handles = 0
        self._tickets = 0
        self._replies: dict[int, tuple[bool, Any]] = {}
        self._closed = False

    # ------------------------------------------------------------------ requests
    def _send(self, kind: str, *body, wait: bool) -> int | None:
        """Send a request; its ticket (None: no reply is wanted)."""
        if self._closed:
            raise SidecarError("the sidecar is closed")
        ticket = None
        if wait:
            self._tickets += 1
            ticket = self._tickets
        try:
            self._down.send((kind, ticket, *body))
        except (BrokenPipeError, ConnectionResetError, EOFError):
            raise SidecarError(self._death()) from None
        if not wait and self._up.poll():  # an earlier request that did not wait failed there
            self._receive()
        return ticket

    def _receive(self) -> None:
        """Read one reply (kept by its ticket); raise the failure of a request that did not
        wait."""
        try:
            got, ok, value = self._up.recv()
        except (EOFError, ConnectionResetError):
            raise SidecarError(self._death()) from None
        if ok is None:
            raise _error(value)
        self._replies[got] = (ok, value)

    def result(self, ticket: int) -> Any:
        """Wait for the result of a :meth:`submit` (its error raised here)."""
        while ticket not in self._replies:
            self._receive()
        ok, value = self._replies.pop(ticket)
        if not ok:
            raise _error(value)
        return value

    def submit(self, fn: Callable | str, *args, **kwargs) -> int:
        """Start ``fn(*args, **kwargs)`` in the sidecar once its warm-up is done; a ticket
        for :meth:`result`. ``fn``: a module-level function, or its ``"module:name"``
        (imported there, not here)."""
        return self._send("call", fn, args, kwargs, wait=True)

    def call(self, fn: Callable | str, *args, **kwargs) -> Any:
        """``fn(*args, **kwargs)`` in the sidecar once its warm-up is done (``fn`` as for
        :meth:`submit`); its result (pickled back)."""
        return self.result(self.submit(fn, *args, **kwargs))

    def new(self, fn: Callable | str, *args, **kwargs) -> int:
        """Keep ``fn(*args, **kwargs)`` in the sidecar; its handle. What it keeps is closed
        (``close()``, if it has one) when the sidecar ends, the last made first."""
        self._handles += 1
        self.result(self._send("new", self._handles, fn, args, kwargs, wait=True))
        return self._handles

    def send(self, handle: int, method: str, *args) -> None:
        """Call ``method(*args)`` of a kept object without waiting; an error there is raised
        by the next request (a ``send`` once it has arrived here, or one that waits)."""
        self._send("method", handle, method, args, wait=False)

    def call_method(self, handle: int, method: str, *args) -> Any:
        """Call ``method(*args)`` of a kept object; its result."""
        return self.result(self._send("method", handle, method, args, wait=True))

    def _death(self) -> str:
        self._reap(kill=True)
        return f"the sidecar process ({self.pid}) has died"

    # ------------------------------------------------------------------ ending
    def close(self, timeout_s: float = 120.0) -> None:
        """End the sidecar: it finishes what it was sent, closes what it keeps and exits;
        waits up to ``timeout_s`` for it (then kills it). Idempotent."""
        if self._closed:
            return
        self._closed = True
        self._down.close()
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                if os.waitpid(self.pid, os.WNOHANG)[0]:
                    break
            except ChildProcessError:  # reaped already (it died)
                break
            # the sidecar may be blocked writing a reply nobody will read: read them
            while self._up.poll(0.02):
                try:
                    self._up.recv()
                except (EOFError, OSError):
                    break
        else:
            self._reap(kill=True)
        self._up.close()

    def _reap(self, kill: bool) -> None:
        with contextlib.suppress(ProcessLookupError, ChildProcessError):
            if kill:
                os.kill(self.pid, signal.SIGKILL)
            os.waitpid(self.pid, 0)

    def __enter__(self) -> Sidecar:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def _error(value) -> BaseException:
    """The exception to raise here for a failure there: a CnnavError or a failed write of
    the place's (:func:`_as_is`) as it was, else a SidecarError with the sidecar's
    traceback."""
    return value if isinstance(value, BaseException) else SidecarError(
        f"in the sidecar process:\n{value}")


def _as_is(exc: BaseException) -> bool:
    """An error the sidecar sends back as it is, not as a traceback: a CnnavError, or a
    write that failed for the place's reasons (a full disk: :data:`cnnav.runs.WRITE_ERRNOS`),
    which the job reports as one line."""
    return isinstance(exc, CnnavError) or (isinstance(exc, OSError)
                                           and exc.errno in WRITE_ERRNOS)


def _function(fn: Callable | str) -> Callable:
    """``fn``, or the function a ``"module:name"`` names (``name`` may be dotted)."""
    if callable(fn):
        return fn
    module, _, name = fn.partition(":")
    obj = importlib.import_module(module)
    for part in name.split("."):
        obj = getattr(obj, part)
    return obj


def _warm(modules: tuple[str, ...]) -> None:  # pragma: no cover - runs in the child
    """Import each module; one that fails is only a cold start for what follows (whose
    import then says why)."""
    for name in modules:
        with contextlib.suppress(Exception):
            importlib.import_module(name)


def _serve(requests: Connection, replies: Connection, warm: tuple[str, ...]) -> int:  # pragma: no cover - runs in the child
    """The sidecar's loop: requests until the end of the pipe, then close what it keeps."""
    kept: dict[int, Any] = {}
    warming = None
    if warm:  # beside the log's requests; a call waits for it (it may use what it warms)
        warming = threading.Thread(target=_warm, args=(warm,), daemon=True)
        warming.start()
    failed: str | BaseException | None = None  # a request that did not wait failed
    try:
        while True:
            try:
                kind, ticket, *body = requests.recv()
            except EOFError:
                return 0
            if failed is not None:  # everything after a failure fails with it
                if ticket is not None:
                    replies.send((ticket, False, failed))
                continue
            try:
                if kind == "call":
                    if warming is not None:
                        warming.join()
                        warming = None
                    fn, args, kwargs = body
                    value = _function(fn)(*args, **kwargs)
                elif kind == "new":
                    handle, fn, args, kwargs = body
                    kept[handle] = _function(fn)(*args, **kwargs)
                    value = None
                else:  # method
                    handle, name, args = body
                    value = getattr(kept[handle], name)(*args)
            except BaseException as exc:
                why = exc if _as_is(exc) else traceback.format_exc()[-8000:]
                if ticket is None:  # reported at once: the next send() raises it
                    failed = why
                    replies.send((None, None, why))
                else:
                    replies.send((ticket, False, why))
                continue
            if ticket is not None:
                replies.send((ticket, True, value))
    finally:
        for obj in reversed(list(kept.values())):
            with contextlib.suppress(BaseException):
                if hasattr(obj, "close"):
                    obj.close()


class SidecarLog:
    """A :class:`cnnav.records.Recorder` whose MCAP log the sidecar writes: the
    :class:`~cnnav.recording.mcap_log.McapRecorder` that ``open_log(path, *args, **kwargs)``
    makes there (``open_log`` may be the recorder's class) records the rows
    (:func:`~cnnav.recording.mcap_log.log_row`) sent to it every ``batch`` actions or
    ``interval_s`` [s, wall clock], whichever comes first. The file is the one the
    recorder would write in this process (the same messages in the same order; chunks end
    where its own flush rule ends them). ``close()`` waits until the file is complete."""

    def __init__(self, sidecar: Sidecar, open_log: Callable, path: Path, *args,
                 batch: int = 100, interval_s: float = 0.5, **kwargs):
        from cnnav.recording.mcap_log import log_row

        self._sidecar = sidecar
        self._row = log_row
        self._handle = sidecar.new(open_log, path, *args, **kwargs)
        self.path = Path(path)
        self.batch = int(batch)
        self.interval_s = float(interval_s)
        self._rows: list[tuple] = []
        self._started = False
        self._sent_at = time.monotonic()
        self._closed = False

    def record(self, rec: StepRecord) -> None:
        if self._closed:
            raise RuntimeError(f"{self.path}: record() after close()")
        self._rows.append(self._row(rec, start=not self._started))
        self._started = True
        if len(self._rows) >= self.batch or time.monotonic() - self._sent_at >= self.interval_s:
            self._send()

    def _send(self) -> None:
        rows, self._rows = self._rows, []
        self._sent_at = time.monotonic()
        if rows:
            self._sidecar.send(self._handle, "record_rows", rows)

    def close(self) -> None:
        """Send what is left and wait for the complete file; idempotent."""
        if self._closed:
            return
        self._closed = True
        self._send()
        self._sidecar.call_method(self._handle, "close")

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self) -> SidecarLog:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_log(path: Path, config: ExperimentConfig, arena, extra: dict, sidecar=None):
    """An MCAP recorder for a run, its metadata holding seed, version and ``extra``; written
    by ``sidecar`` (a :class:`Sidecar`) if given, else in this process."""
    from cnnav import __version__
    from cnnav.recording.mcap_log import McapRecorder

    if sidecar is not None:
        return SidecarLog(sidecar, open_log, path, config, arena, extra)

    meta = {"seed": str(config.seed), "cnnav_version": __version__,
            **{k: str(v) for k, v in extra.items()}}
    return McapRecorder(path, config, arena, meta)
