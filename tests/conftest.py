from __future__ import annotations

import os
import signal
import sys

# This machine sets PYTHONDONTWRITEBYTECODE=1, and pip then installs without byte-code: every
# Python process of the suite (xdist workers, the `python -m cnnav` runs of the signal tests
# and their pool workers) compiled numpy, numba, matplotlib, pydantic, ... from source again:
# 1.2 s of CPU to import cnnav.jobs.compare instead of 0.4 s, 30 s of the suite's CPU. The
# suite writes byte-code into its own venv instead (the first run compiles, the rest reuse).
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
sys.dont_write_bytecode = False

if os.environ.get("PYTEST_XDIST_WORKER"):
    import atexit

    # An xdist worker, once its results are sent and the exit handlers registered after this
    # one have run (Ray's, multiprocessing's pools, ...), leaves without the interpreter's
    # finalization: with torch loaded that took 1.3 s, which the controller waited for at the
    # end of every run. Children die with their parent (forkserver, PR_SET_PDEATHSIG).
    atexit.register(os._exit, 0)

# Agg for anything that would import pyplot (cnnav never does: tests/importguard.py), here and
# in every process the suite starts; set, not imported: the controller, which starts the
# workers, imports neither matplotlib nor cnnav (0.26 s sooner)
os.environ["MPLBACKEND"] = "Agg"

from pathlib import Path  # noqa: E402
from typing import TYPE_CHECKING  # noqa: E402

import pytest  # noqa: E402

if TYPE_CHECKING:
    from cnnav.arena import Arena
    from cnnav.config import ExperimentConfig

REPO = Path(__file__).resolve().parents[1]


def pytest_collection_finish(session):
    """An xdist worker, its tests collected: what its imports and the collection made
    (numpy's, numba's, llvmlite's, pydantic's objects, the test items: ~300,000 objects) is
    frozen out of the garbage collector's scans, after a last collection (no cycle of garbage
    is kept). The objects the tests make are collected as usual. Each full collection of a
    worker then scans what its tests made, not the modules too: the workers' collections took
    ~4.7 s of CPU a run."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        import gc

        gc.collect()
        gc.freeze()


@pytest.hookimpl(tryfirst=True)
def pytest_unconfigure(config):
    """An xdist worker's session is over (its results are with the controller): the objects
    still alive are frozen out of the two full garbage collections with which pytest ends
    (for unraisable exceptions of finalizers; 0.3 s each in a worker that has loaded torch,
    ~1.5 s of CPU a run in all). A worker leaves without finalizing them anyway (above);
    unraisable exceptions raised during the tests are reported test by test, as before."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        import gc

        gc.freeze()


def pytest_configure(config):
    """Compile the numba kernels once, here, before the xdist workers start (a no-op once
    numba's cache holds them): in a fresh clone the workers and the `python -m cnnav` runs of
    the signal tests otherwise all compiled the same kernels at the same time (a fresh clone's
    first run: 97 s instead of 55 s).

    And Python's Ctrl-C handler back: a suite started with SIGINT ignored (a script's
    background job, ``pytest &``) would hand SIG_IGN on to its workers and subprocesses, and
    the Ctrl-C tests would see none of their SIGINTs."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    _build_each_cli_once()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        return
    # the kernels' cache is keyed by their source files' stat: once warmed for these sources
    # (pytest's cache remembers), loading them here again would only delay the workers' start
    cache = getattr(config, "cache", None)
    stamp = _sources_stamp()
    if cache is not None and cache.get("cnnav/kernels_warmed_for", None) == stamp:
        return
    _warm_kernels()
    if cache is not None:
        cache.set("cnnav/kernels_warmed_for", stamp)


def _build_each_cli_once() -> None:
    """typer's ``CliRunner.invoke(app, ...)`` builds the click command from the signatures of
    every command on each call (19 ms; the suite's 182 calls: 3.4 s of CPU). Built once per
    app, as a ``cnnav`` process builds it once: click commands are made to be invoked again
    (the command holds no state of an invocation; the functions it calls are those
    registered at import either way)."""
    import functools

    import typer.testing

    typer.testing._get_command = functools.cache(typer.testing._get_command)


def _sources_stamp() -> str:
    """The numba version and the (path, mtime, size) of every cnnav source file."""
    import hashlib
    from importlib.metadata import version

    h = hashlib.sha256(f"{version('numba')} {sys.executable}".encode())
    for f in sorted((REPO / "cnnav").rglob("*.py")):
        st = f.stat()
        h.update(f"{f.relative_to(REPO)} {st.st_mtime_ns} {st.st_size}\n".encode())
    return h.hexdigest()


def _warm_kernels() -> None:
    import numpy as np
    import pymunk

    from cnnav.config import RDCNNConfig
    from cnnav.jobs.executor import warm_kernels
    from cnnav.model.rdcnn import settle, settler_for
    from cnnav.robot import raycast, world

    rng = np.random.default_rng(0)
    for params in (RDCNNConfig(), RDCNNConfig(integrator="euler", dt=0.01)):
        for n in (1, 40, 2000):  # one lattice, the serial batch, the parallel batch
            x1 = rng.uniform(-1, 1, (n, 4, 4))
            x2 = rng.uniform(-0.005, 0.005, (n, 4, 4))
            settle(x1[0] if n == 1 else x1, x2[0] if n == 1 else x2, params)
        settler_for(params).code(x1[0], x2[0])
    warm_kernels()  # what the workers' tasks load (the sonar kernels among them)
    empty = raycast.static_geometry(pymunk.Space(), world.wall_filter())
    raycast.first_hit(0.0, 0.0, 1.0, 0.0, *empty)  # the tests' own entry point


#: pytest's cache key of the last run's seconds per test file
FILE_SECONDS = "cnnav/seconds_per_file"


def pytest_collection_modifyitems(config, items):
    """The files marked ``slow`` (subprocess chains, a real Ray, the link's timeouts) first,
    then the others longest first by the last run's times (pytest's cache; a new file: as
    collected): with --dist loadfile --no-loadscope-reorder a worker takes whole files in
    this order (xdist's default reorders by number of tests), and a long file started last is
    the suite's wall time (longest first: 45 s instead of 50-55 s on 2 cores; the quick ones
    at the end fill the gaps). Every worker reads the same cache, so all collect one order.
    ``pytest -m "not slow"``: the quick rest."""
    cache = getattr(config, "cache", None)
    seconds = (cache.get(FILE_SECONDS, None) if cache is not None else None) or {}

    def key(item):
        return (item.get_closest_marker("slow") is None,
                -seconds.get(item.nodeid.split("::")[0], 0.0))

    items.sort(key=key)


_seconds_run: dict[str, float] = {}


def pytest_runtest_logreport(report):
    """The controller (or a run without xdist) adds up each file's test times."""
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        f = report.nodeid.split("::")[0]
        _seconds_run[f] = _seconds_run.get(f, 0.0) + report.duration


def pytest_sessionfinish(session, exitstatus):
    """Keep this run's seconds per file for the next one's order, beside those of the files
    it did not run (a run that passed: an interrupted one has files cut short)."""
    cache = getattr(session.config, "cache", None)
    if cache is None or os.environ.get("PYTEST_XDIST_WORKER") or exitstatus != 0:
        return
    seconds = {**(cache.get(FILE_SECONDS, None) or {}),
               **{f: round(t, 2) for f, t in _seconds_run.items()}}
    cache.set(FILE_SECONDS, dict(sorted(seconds.items())))


#: test files one xdist worker runs together: all three import torch and Stable-Baselines3
#: (~4 s of CPU in each process that trains a PPO), which, each in a worker of its own, the
#: 2-core machine paid three times
SAME_WORKER = {"torch": ("tests/rl/", "tests/jobs/test_compare_baselines.py")}


def pytest_xdist_make_scheduler(config, log):
    """``--dist loadfile``, but each group of :data:`SAME_WORKER` one unit of work."""
    from xdist.scheduler import LoadFileScheduling

    class Scheduling(LoadFileScheduling):
        def _split_scope(self, nodeid: str) -> str:
            for group, prefixes in SAME_WORKER.items():
                if nodeid.startswith(prefixes):
                    return group
            return super()._split_scope(nodeid)

    return Scheduling(config, log) if config.getvalue("dist") == "loadfile" else None


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def default_config_path() -> Path:
    return REPO / "configs" / "default.yaml"


@pytest.fixture
def config() -> ExperimentConfig:
    """The model defaults in the three-room arena, without sonar noise (exact readings)."""
    from cnnav.config import ExperimentConfig

    return ExperimentConfig(robot={"sonar": {"noise_m": 0.0}})


@pytest.fixture
def three_rooms() -> Arena:
    from cnnav.arena import load_arena

    return load_arena("three_rooms")


@pytest.fixture
def no_figures(monkeypatch):
    """Jobs write no PNG (each kind of figure set is tested once, in the jobs' tests): learn,
    test and basins figures; the learn summary then lists no figures."""
    import cnnav.draw.basins as basins
    import cnnav.draw.learning as learning
    import cnnav.draw.trajectory as trajectory

    monkeypatch.setattr(learning, "plot_learning", lambda *a, **k: [])
    for name in ("plot_basins", "plot_legend", "plot_fig3"):
        monkeypatch.setattr(basins, name, lambda *a, **k: None)
    for name in ("plot_trajectory", "plot_pattern_sequence", "plot_distance"):
        monkeypatch.setattr(trajectory, name, lambda *a, **k: None)
