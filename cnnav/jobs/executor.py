"""Where the tasks of ``cnnav compare`` and ``cnnav sweep`` run: one small interface, three
executors.

* :class:`LocalExecutor`: a pool of ``jobs`` worker processes (the default), forked from a
  fork server on Linux (:func:`worker_context`), spawned elsewhere.
* :class:`InlineExecutor`: every task at once in this process (a real robot, ``--jobs 1``).
* :class:`RayExecutor`: Ray tasks, on a local Ray or an existing cluster (``--address``).

A task is a module-level function and its (picklable) arguments; it *returns* its results
(a model's content, not a path on the worker's disk), so no shared filesystem is needed and
the parent writes every file. Use an executor as a context manager::

    with make_executor("local", jobs=2) as ex:
        ex.submit(key, fn, *args)
        for key, result in ex.as_completed():   # also picks up tasks submitted meanwhile
            ...

:meth:`Executor.cancel` stops what is in flight (pending tasks are dropped, the worker
processes are terminated: no orphans); on exit (also through an exception) the executor is
cancelled. The local workers set ``PR_SET_PDEATHSIG`` on Linux, so they die with a parent
that was SIGKILLed. :func:`~cnnav.signals.stop_signals` turns SIGINT and SIGTERM into
:class:`~cnnav.signals.Interrupted` in the parent, remembering which signal it was (exit code
128 + it).
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any

from cnnav.errors import CnnavError
from cnnav.signals import Interrupted, stop_signals  # noqa: F401 - the jobs' names for them

EXECUTORS = ("local", "inline", "ray")
RAY_MISSING = "--executor ray needs the ray extra: pip install 'cnnav[ray]'"


# --------------------------------------------------------------------------- the interface
class Executor:
    """Submit tasks by key, take results as they complete, cancel what is in flight."""

    def submit(self, key: Any, fn: Callable, *args) -> None:
        raise NotImplementedError

    @property
    def pending(self) -> int:
        raise NotImplementedError

    def next_completed(self) -> tuple[Any, Any]:
        """Block until a task completes: its key and result (its exception is raised)."""
        raise NotImplementedError

    def as_completed(self) -> Iterator[tuple[Any, Any]]:
        """(key, result) of every task as it completes, until none is pending (tasks
        submitted while iterating are included)."""
        while self.pending:
            yield self.next_completed()

    def cancel(self) -> None:
        """Drop pending tasks and stop running ones (terminating worker processes)."""

    def interrupt(self, grace: float) -> list[tuple[Any, Any]]:
        """Drop pending tasks, ask running ones to stop (a phase loop ends after its current
        action) and return (key, result) of those that complete within ``grace`` seconds;
        then :meth:`cancel` the rest. Default: cancel at once."""
        self.cancel()
        return []

    def close(self) -> None:
        """Release the workers once every task is done."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is not None or self.pending:
            self.cancel()
        self.close()
        return False


class InlineExecutor(Executor):
    """Runs the tasks one after the other, in this process, in the order submitted (one real
    robot); a task runs when its result is asked for."""

    def __init__(self):
        self._queue: list[tuple[Any, Callable, tuple]] = []

    def submit(self, key, fn, *args):
        self._queue.append((key, fn, args))

    @property
    def pending(self) -> int:
        return len(self._queue)

    def next_completed(self):
        key, fn, args = self._queue.pop(0)
        return key, fn(*args)

    def cancel(self):
        self._queue.clear()


def die_with_parent() -> None:
    """SIGKILL this process when its parent ends, even a SIGKILLed parent (Linux's
    PR_SET_PDEATHSIG; elsewhere nothing)."""
    if not sys.platform.startswith("linux"):  # pragma: no cover
        return
    import ctypes

    PR_SET_PDEATHSIG = 1
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() == 1:  # the parent ended before prctl took effect
        os._exit(1)


def warm_kernels() -> None:
    """Load the compiled kernels a task uses (compiling them if numba's cache has not got
    them): the settle kernel of the default parameters, the sonar kernels and the compiled
    motion loops, by two actions of the simulator in the bundled default arena (the first
    after a reset takes pymunk's own step). Changes no result."""
    import numpy as np

    from cnnav.config import ExperimentConfig
    from cnnav.model.rdcnn import settler_for
    from cnnav.robot.interface import Action
    from cnnav.robot.sim import SimRobot

    cfg = ExperimentConfig()
    settler_for(cfg.rdcnn).code(np.zeros((4, 4)), np.full((4, 4), 1e-3))
    robot = SimRobot.from_config(cfg)
    robot.reset(rng=np.random.default_rng(0))
    for _ in range(2):
        robot.act(Action(10.0, 0.05))
    robot.close()


def _worker_init() -> None:
    """Local workers only record a Ctrl-C (:class:`cnnav.phases.StopRequest`): a phase loop
    then stops after its current action, also one that had not started when the signal came
    (a terminal's Ctrl-C and the parent's forwarded one can both arrive before a learning
    run's first action), so a worker is never broken while it computes results; the parent
    decides. They die with their parent (:func:`die_with_parent`)."""
    from cnnav.phases import StopRequest

    signal.signal(signal.SIGINT, StopRequest())
    die_with_parent()
    pid_file = os.environ.get("CNNAV_WORKER_PIDS")
    if pid_file:  # for tests: where the workers are, to check that none survives
        with open(pid_file, "a") as fh:
            fh.write(f"{os.getpid()}\n")


#: what the fork server imports and warms once (:func:`worker_context`)
WORKER_PRELOAD = "cnnav.jobs.forkserver"


def worker_context() -> mp.context.BaseContext:
    """How local workers start. Linux: forked from a fork server (a fresh single-threaded
    process, started with the first pool of this process, that has imported the tasks'
    modules and loaded the compiled kernels once: :mod:`cnnav.jobs.forkserver`), so a worker
    starts in milliseconds instead of ~1 s of CPU for its imports and kernels; elsewhere,
    spawned. Neither copies this process's state (threads, a half-written log). The server
    ignores Ctrl-C and dies with this process, and its workers with it (PR_SET_PDEATHSIG)."""
    if sys.platform.startswith("linux"):
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload([WORKER_PRELOAD])
        return ctx
    return mp.get_context("spawn")  # pragma: no cover - not Linux


class LocalExecutor(Executor):
    """A pool of ``jobs`` worker processes (:func:`worker_context`)."""

    def __init__(self, jobs: int):
        self._pool = cf.ProcessPoolExecutor(max_workers=jobs, mp_context=worker_context(),
                                            initializer=_worker_init)
        self._futures: dict[cf.Future, Any] = {}

    def submit(self, key, fn, *args):
        self._futures[self._pool.submit(fn, *args)] = key

    @property
    def pending(self) -> int:
        return len(self._futures)

    def next_completed(self):
        done, _ = cf.wait(list(self._futures), return_when=cf.FIRST_COMPLETED)
        fut = next(iter(done))
        key = self._futures.pop(fut)
        return key, fut.result()

    def worker_pids(self) -> list[int]:
        return [p.pid for p in (self._pool._processes or {}).values() if p.pid]

    def interrupt(self, grace):
        # the tasks already handed to the workers; queued ones never start (the workers are
        # killed below). Futures are not cancelled: Python 3.11's pool fails a cancelled
        # future it finds pending when its workers die (InvalidStateError in its thread)
        running = {f: k for f, k in self._futures.items() if f.running()}
        for pid in self.worker_pids():
            try:
                os.kill(pid, signal.SIGINT)
            except ProcessLookupError:
                pass
        out = []
        deadline = time.monotonic() + grace
        try:
            while running and time.monotonic() < deadline:
                done, _ = cf.wait(list(running), timeout=deadline - time.monotonic(),
                                  return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    key = running.pop(fut)
                    del self._futures[fut]
                    if fut.exception() is None:
                        out.append((key, fut.result()))
        except KeyboardInterrupt:  # another Ctrl-C: stop waiting
            pass
        self.cancel()
        return out

    def cancel(self):
        self._futures.clear()
        procs = list((self._pool._processes or {}).values())
        for p in procs:
            if p.is_alive():
                p.kill()
        for p in procs:
            p.join(timeout=5)
        self._pool.shutdown(wait=True)

    def close(self):
        self._pool.shutdown(wait=True)


def _call(fn, *args):
    return fn(*args)


class RayExecutor(Executor):
    """Ray tasks (one CPU each): a local Ray with ``jobs`` CPUs, or the cluster at
    ``address``. Workers need cnnav installed (a local Ray's workers share this venv)."""

    def __init__(self, jobs: int | None, address: str | None = None):
        try:
            import ray
        except ImportError:
            raise CnnavError(RAY_MISSING) from None
        self._ray = ray
        self._started = not ray.is_initialized()
        if self._started:
            kwargs = {"include_dashboard": False, "log_to_driver": False}
            if address is None:
                kwargs["num_cpus"] = jobs
            ray.init(address=address, **kwargs)
        self._remote = ray.remote(num_cpus=1, max_retries=0)(_call)
        self._refs: dict[Any, Any] = {}

    def submit(self, key, fn, *args):
        self._refs[self._remote.remote(fn, *args)] = key

    @property
    def pending(self) -> int:
        return len(self._refs)

    def next_completed(self):
        ready: list = []
        while not ready:  # short waits: a signal gets through between them
            ready, _ = self._ray.wait(list(self._refs), num_returns=1, timeout=0.2)
        ref = ready[0]
        key = self._refs.pop(ref)
        try:
            return key, self._ray.get(ref)
        except self._ray.exceptions.RayTaskError as exc:
            cause = exc.as_instanceof_cause()
            raise cause from None

    def cancel(self):
        for ref in self._refs:
            self._ray.cancel(ref, force=True)
        self._refs.clear()

    def close(self):
        if self._started:
            self._ray.shutdown()


def check_executor(kind: str, jobs: int | None = None, address: str | None = None) -> None:
    """Raise :class:`CnnavError` for arguments :func:`make_executor` would refuse (call it
    before creating a run directory)."""
    if kind not in EXECUTORS:
        raise CnnavError(f"--executor: {kind!r}: choose {', '.join(EXECUTORS)}")
    if jobs is not None and jobs < 1:
        raise CnnavError(f"--jobs: must be at least 1 (got {jobs})")
    if address is not None and kind != "ray":
        raise CnnavError("--address: only with --executor ray")
    if kind == "ray":
        import importlib.util

        if importlib.util.find_spec("ray") is None:
            raise CnnavError(RAY_MISSING)


def make_executor(kind: str, jobs: int | None = None, address: str | None = None) -> Executor:
    """``local`` (``jobs`` processes, default the cores), ``inline`` or ``ray``."""
    check_executor(kind, jobs, address)
    if kind == "inline":
        return InlineExecutor()
    if kind == "ray":
        return RayExecutor(jobs, address)
    return LocalExecutor(jobs or os.cpu_count() or 1)
