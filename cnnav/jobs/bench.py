"""``cnnav bench``: speed figures of this machine, with the issues' targets.

Every row is measured after a JIT warm-up (numba ``cache=True`` also keeps the compiled code
between runs). Rows: RD-CNN single settle, batched settles, the 201x201 basins map; later
parts add the simulator and learning.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cnnav import __version__
from cnnav.basins import basins_map
from cnnav.config import ExperimentConfig
from cnnav.rdcnn import Settler, initial_conditions


@dataclass(frozen=True)
class BenchRow:
    key: str
    label: str
    value: float
    unit: str
    target: str
    ok: bool | None


def _stimuli(rng, n):
    return rng.uniform(-1.0, 1.0, size=(n, 6))


def bench_settle_single(config: ExperimentConfig, n: int = 2000) -> BenchRow:
    rng = np.random.default_rng(config.seed)
    settle = Settler(config.rdcnn)
    x1, x2 = initial_conditions(_stimuli(rng, n), rng, config.rdcnn.x2_init)
    for k in range(20):
        settle(x1[k], x2[k])
    times = np.empty(n)
    for k in range(n):
        t0 = time.perf_counter()
        settle(x1[k], x2[k])
        times[k] = time.perf_counter() - t0
    us = float(np.median(times) * 1e6)
    return BenchRow("settle_single_us", "RD-CNN settle, one lattice (median)", us, "us",
                    "<= 100", us <= 100)


def bench_settle_batch(config: ExperimentConfig, n: int = 10_000) -> BenchRow:
    rng = np.random.default_rng(config.seed + 1)
    settle = Settler(config.rdcnn)
    x1, x2 = initial_conditions(_stimuli(rng, n), rng, config.rdcnn.x2_init)
    settle(x1[:256], x2[:256])
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        settle(x1, x2)
        best = min(best, time.perf_counter() - t0)
    rate = n / best
    return BenchRow("settle_batch_lattices_per_s", f"RD-CNN settle, batch of {n:,}", rate,
                    "lattices/s", ">= 20,000", rate >= 20_000)


def bench_basins(config: ExperimentConfig, n: int = 201) -> BenchRow:
    settle = Settler(config.rdcnn)
    basins_map(5, np.random.default_rng(0), config.rdcnn, settler=settle)
    t0 = time.perf_counter()
    basins_map(n, np.random.default_rng(config.seed), config.rdcnn, settler=settle)
    wall = time.perf_counter() - t0
    return BenchRow("basins_201_s", f"basins map {n}x{n} (compute)", wall, "s", "<= 3", wall <= 3)


#: the benchmarks, in table order; later parts append theirs
BENCHES: tuple[Callable[[ExperimentConfig], BenchRow], ...] = (
    bench_settle_single,
    bench_settle_batch,
    bench_basins,
)


def machine() -> dict:
    return {
        "cnnav_version": __version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "numpy": np.__version__,
        "numba": __import__("numba").__version__,
    }


def run_bench(config: ExperimentConfig, only: list[str] | None = None, progress=None) -> list[BenchRow]:
    """Run the benchmarks (or those whose key contains one of ``only``)."""
    rows = []
    for bench in BENCHES:
        name = bench.__name__.removeprefix("bench_")
        if only and not any(o in name for o in only):
            continue
        if progress:
            progress(name)
        rows.append(bench(config))
    return rows


def bench_json(rows: list[BenchRow], config: ExperimentConfig) -> dict:
    return {
        "machine": machine(),
        "config": {"rdcnn": config.rdcnn.model_dump(mode="json")},
        "rows": {
            r.key: {"label": r.label, "value": r.value, "unit": r.unit, "target": r.target,
                    "ok": r.ok}
            for r in rows
        },
    }
