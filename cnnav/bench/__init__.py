"""``cnnav bench``: speed figures of this machine, with the issues' targets.

Every row is measured after a JIT warm-up (numba ``cache=True`` also keeps the compiled code
between runs). Rows: RD-CNN single settle, batched settles, the 201x201 basins map, the
simulated world alone, the MCAP log, actions over the P3-AT link against the emulated MobileSim
(real time, ~30 s), a full default learning run; ``--only compare`` adds the
default ``cnnav compare`` (minutes), ``--only sac`` a SAC training of the motor map's budget
and where its time goes (minutes; the rl extra).
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cnnav import __version__
from cnnav.config import ExperimentConfig
from cnnav.model.basins import basins_map
from cnnav.model.rdcnn import Settler, initial_conditions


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


def _median_us(call, x1, x2) -> float:
    for k in range(20):
        call(x1[k], x2[k])
    times = np.empty(len(x1))
    for k in range(len(x1)):
        t0 = time.perf_counter()
        call(x1[k], x2[k])
        times[k] = time.perf_counter() - t0
    return float(np.median(times) * 1e6)


def bench_settle_single(config: ExperimentConfig, n: int = 2000) -> list[BenchRow]:
    """One lattice: ``Settler.code`` (the controller's call) and ``Settler.__call__``."""
    rng = np.random.default_rng(config.seed)
    settle = Settler(config.rdcnn)
    x1, x2 = initial_conditions(_stimuli(rng, n), rng, config.rdcnn.x2_init)
    us = _median_us(settle.code, x1, x2)
    full = _median_us(settle, x1, x2)
    return [
        BenchRow("settle_single_us", "RD-CNN settle, one lattice (median, Settler.code)", us,
                 "us", "<= 20", us <= 20),
        BenchRow("settle_single_full_us", "RD-CNN settle, one lattice (median, SettleResult)",
                 full, "us", "", None),
    ]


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
                    "lattices/s", ">= 100,000", rate >= 100_000)


def bench_basins(config: ExperimentConfig, n: int = 201) -> BenchRow:
    settle = Settler(config.rdcnn)
    basins_map(5, np.random.default_rng(0), config.rdcnn, settler=settle)
    t0 = time.perf_counter()
    basins_map(n, np.random.default_rng(config.seed), config.rdcnn, settler=settle)
    wall = time.perf_counter() - t0
    return BenchRow("basins_201_s", f"basins map {n}x{n} (compute)", wall, "s", "<= 0.5", wall <= 0.5)


def bench_world(config: ExperimentConfig) -> BenchRow:
    from cnnav.bench.world import bench_world as world

    world(config, 200, seed=config.seed)  # warm-up
    rate = world(config, 3000, seed=config.seed)["world_actions_per_s"]
    return BenchRow("world_actions_per_s", "simulated world alone, random actions", rate,
                    "actions/s", ">= 10,000", rate >= 10_000)


def bench_mcap(config: ExperimentConfig) -> BenchRow:
    from cnnav.bench.mcap import bench_mcap as mcap

    us = mcap(5000)["mcap_us_per_action"]
    return BenchRow("mcap_us_per_action", "MCAP log, one action's messages", us, "us", "", None)


def bench_link(config: ExperimentConfig, n: int = 20, episode: int = 40) -> list[BenchRow]:
    """Actions over the P3-AT link against the emulated MobileSim (AMRISim's P3-AT) in real
    time: ``n`` random actions on an open floor against the true pose, and issue 25's fixed
    P0 episode of ``episode`` actions in the config's arena."""
    from cnnav.bench.link import bench_episode
    from cnnav.bench.link import bench_link as link

    got = link(config, n)
    s, turn, dist = got["link_s_per_action"], got["link_heading_err_deg"], got["link_distance_err_mm"]
    run = bench_episode(config, episode)
    ep, per_action = run["link"], run["wall_s"] / max(run["actions"], 1)
    wrong = ep["outside_tolerance"] + got["link"]["outside_tolerance"]
    swings = ep["oscillations"] + ep["reversals"] + got["link"]["oscillations"] \
        + got["link"]["reversals"]  # fmt: skip
    return [
        BenchRow("link_episode_s_per_action", f"P3-AT link vs emulated AMRISim, fixed P0, "
                 f"{episode} actions (the episode's wall time per action)", per_action,
                 "s/action", "<= 3", per_action <= 3),
        BenchRow("link_episode_act_s", "... of which driving the action (act)",
                 ep["s_per_action"], "s/action", "", None),
        BenchRow("link_episode_blocked", "... actions blocked (a wall: stall bits, no motion)",
                 ep["blocked"], "actions", "", None),
        BenchRow("link_s_per_action", f"... {n} random actions on an open floor (mean)", s,
                 "s/action", "", None),
        BenchRow("link_heading_err_deg", "... largest rotation error (true pose)", turn, "deg",
                 "<= 2", turn <= 2),
        BenchRow("link_distance_err_mm", "... largest distance error (true pose)", dist, "mm",
                 "<= 10", dist <= 10),
        BenchRow("link_outside_tolerance", "... actions outside tolerance (both runs)", wrong,
                 "actions", "0", wrong == 0),
        BenchRow("link_oscillations", "... oscillations and reversals (both runs)", swings,
                 "motions", "0", swings == 0),
    ]


def _learn_run(config: ExperimentConfig):
    import tempfile

    from cnnav.jobs.learn import run_learn

    with tempfile.TemporaryDirectory() as tmp:
        cfg = config.model_copy(update={"output_dir": tmp})
        t0 = time.perf_counter()
        _, summary = run_learn(cfg, Path(tmp) / "run", log=True)
        return summary, time.perf_counter() - t0


def bench_learn(config: ExperimentConfig) -> list[BenchRow]:
    """A full default learning run (``learning.max_actions``), logging included, after the
    compiled kernels are loaded (as in a compare's worker; alone, ``--only learn``, they would
    be loaded in the run)."""
    from cnnav.jobs.executor import warm_kernels

    warm_kernels()
    summary, wall = _learn_run(config)
    n = summary.actions
    return [
        BenchRow("learn_actions_per_s", "learning loop, MCAP log included", summary.actions_per_s,
                 "actions/s", "", None),
        BenchRow("learn_run_s", f"learning run of {n:,} actions (wall, all outputs)", wall, "s",
                 "<= 3", wall <= 3 if n >= 15_000 else None),
    ]


def bench_compare(config: ExperimentConfig, seeds: int = 10) -> BenchRow:
    """``cnnav compare --seeds 10`` with its other defaults (learning included); opt-in:
    ``--only compare``."""
    import tempfile

    from cnnav.jobs.compare import run_compare

    with tempfile.TemporaryDirectory() as tmp:
        cfg = config.model_copy(update={"output_dir": tmp})
        t0 = time.perf_counter()
        run_compare(cfg, seeds=seeds, out=Path(tmp) / "run")
        wall = time.perf_counter() - t0
    return BenchRow("compare_10_seeds_s", f"cnnav compare --seeds {seeds} (defaults, learning)",
                    wall, "s", "<= 45", wall <= 45)


def bench_sweep(config: ExperimentConfig, seeds: int = 10) -> BenchRow:
    """``cnnav sweep`` of 4 cells (learning.sigma0 0.3, 1.0 x learning.lam 0.99, 0.995) x 10
    seeds with the other defaults; opt-in: ``--only sweep``."""
    import tempfile

    from cnnav.jobs.sweep import build_plan, run_sweep

    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "config.yaml"
        base.write_text(config.model_copy(update={"output_dir": tmp}).to_yaml())
        plan = build_plan([("learning.sigma0", (0.3, 1.0)), ("learning.lam", (0.99, 0.995))],
                          config=base, seeds=seeds)
        t0 = time.perf_counter()
        run_sweep(plan, out=Path(tmp) / "run")
        wall = time.perf_counter() - t0
    return BenchRow("sweep_4x10_s", f"cnnav sweep, 4 cells x {seeds} seeds", wall,
                    "s", "<= 180", wall <= 180)


def _generalise_wall(config: ExperimentConfig, arenas: int, seeds: int) -> tuple[float, int]:
    """Wall time [s] of ``cnnav generalise --family validation --arenas A --seeds S`` (in a
    temporary directory, figures included) and its number of policies."""
    import tempfile

    from cnnav.jobs.generalise import run_generalise

    with tempfile.TemporaryDirectory() as tmp:
        cfg = config.model_copy(update={"output_dir": tmp})
        t0 = time.perf_counter()
        _, summary = run_generalise(cfg, family="validation", arenas=arenas, seeds=seeds,
                                    out=Path(tmp) / "run")
        return time.perf_counter() - t0, len(summary.plan.policies)


#: the smaller runs of the growth rows of ``--only generalise``: (arenas, seeds)
GENERALISE_GROWTH = ((5, 1), (10, 1), (5, 2))


def bench_generalise(config: ExperimentConfig, arenas: int = 20, seeds: int = 5) -> list[BenchRow]:
    """``cnnav generalise --family validation --arenas 20 --seeds 5`` (random, fixed,
    learned and the ceiling from ten headings in each arena, the learning included), then
    how its time grows: the same with (arenas, seeds) of :data:`GENERALISE_GROWTH`; opt-in:
    ``--only generalise``."""
    wall, pols = _generalise_wall(config, arenas, seeds)
    heads = len(config.test.headings_deg)
    rows = [BenchRow("generalise_20x5_s", f"cnnav generalise, {arenas} arenas x {heads} "
                     f"headings x {pols} policies x {seeds} seeds", wall, "s", "<= 900",
                     wall <= 900)]
    for a, n in GENERALISE_GROWTH:
        t, _ = _generalise_wall(config, a, n)
        rows.append(BenchRow(f"generalise_{a}x{n}_s", f"the same, {a} arenas x {n} seeds "
                             f"(growth)", t, "s", "", None))
    return rows


def bench_sac(config: ExperimentConfig) -> list[BenchRow]:
    """SAC training runs of the motor map's budget (15,000 actions, the default baseline: task
    reward) and where their time goes, as an A/B pair in one run: SB3's default
    ``train_freq`` 1 / ``gradient_steps`` 1, then the config's (``baseline.sac``; skipped when
    they are the same). The CPU time of this process beside the wall time shows how much of
    the machine the runs had. Opt-in: ``--only sac``. Needs the rl extra."""
    from cnnav.rl.baseline import budget, require_rl, train_baseline

    require_rl()
    n = budget(config)
    sac = config.baseline.sac
    settings = [(1, 1)] + ([(sac.train_freq, sac.gradient_steps)]
                           if (sac.train_freq, sac.gradient_steps) != (1, 1) else [])
    rows: list[BenchRow] = []
    for freq, grad in settings:
        s = sac.model_copy(update={"train_freq": freq, "gradient_steps": grad})
        cfg = config.model_copy(update={"baseline": config.baseline.model_copy(
            update={"sac": s})})
        cpu0 = time.process_time()
        out = train_baseline(cfg, "sac")
        cpu = time.process_time() - cpu0
        t = out.time_split
        updates = max(0, (n - s.learning_starts) // freq) * grad
        key = f"sac_tf{freq}_g{grad}"
        rows += [
            BenchRow(f"{key}_s", f"SAC training, {n:,} actions, train_freq {freq}, "
                     f"gradient_steps {grad}", out.wall_s, "s", "<= 120", out.wall_s <= 120),
            BenchRow(f"{key}_cpu_s", "  its CPU time (this process)", cpu, "s", "", None),
            BenchRow(f"{key}_gradient_s", f"  of the wall time: {updates:,} gradient steps",
                     t["gradient_steps"], "s", "", None),
            BenchRow(f"{key}_gradient_ms", f"  one gradient step (batch {s.batch_size})",
                     1e3 * t["gradient_steps"] / max(updates, 1), "ms", "", None),
            BenchRow(f"{key}_env_s", f"  of the wall time: {n:,} environment steps",
                     t["env_steps"], "s", "", None),
            BenchRow(f"{key}_rest_s", "  of the wall time: the rest (the policy's actions, "
                     "the buffer)", t["rest"], "s", "", None),
        ]
    return rows


#: the benchmarks, in table order
BENCHES: tuple[Callable[[ExperimentConfig], BenchRow | list[BenchRow]], ...] = (
    bench_settle_single,
    bench_settle_batch,
    bench_basins,
    bench_world,
    bench_mcap,
    bench_link,
    bench_learn,
    bench_compare,
    bench_sweep,
    bench_generalise,
    bench_sac,
)
#: run only when asked for by name (``--only compare``, ``--only sweep``, ``--only
#: generalise``, ``--only link``, ``--only sac``): they take minutes (the link runs in real
#: time)
OPT_IN = ("compare", "sweep", "generalise", "link", "sac")
#: run after the others (their rows keep their place in the table): numba's parallel kernels
#: leave OpenMP threads spinning on the other core for a while, and a single-threaded row
#: measured after them ran up to 30 % slower (world 12,300 actions/s after the batch row,
#: 16,700 alone)
RUN_LAST = ("settle_batch", "basins")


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
    """Run the benchmarks (or those whose name contains one of ``only``; opt-in ones only
    then)."""
    names = [b.__name__.removeprefix("bench_") for b in BENCHES]
    chosen = [(k, bench) for k, (name, bench) in enumerate(zip(names, BENCHES, strict=True))
              if (any(o in name for o in only) if only else name not in OPT_IN)]
    done: dict[int, list[BenchRow]] = {}
    for k, bench in sorted(chosen, key=lambda kb: names[kb[0]] in RUN_LAST):
        if progress:
            progress(names[k])
        got = bench(config)
        done[k] = got if isinstance(got, list) else [got]
    return [row for k in sorted(done) for row in done[k]]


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
