"""``cnnav compare``: the paper's evaluation (§4.3) in one command, over several seeds.

Per seed: a learning run (unless ``--model`` is given), then random, fixed and learned on the
sequences P0-P3 in the learning arena (Tables 2-3) and fixed and learned from ten initial
headings in the second arena (Table 4). Everything runs in parallel processes (``--jobs``);
the learned tests of a seed start as soon as its learning ends.

Outputs in the run directory: ``table2.*``, ``table3.*``, ``table4.*`` (Markdown, CSV, JSON),
``episodes.json`` (every episode), ``summary.json``, figures (``actions.png``,
``collisions.png``: mean and 95 % CI per sequence and policy; ``fig8_P0.png`` and
``fig9_second_arena.png``: a trajectory per policy; ``table4.png``), and ``learn/seed-N/``
with each learning run.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import signal
from dataclasses import replace
from pathlib import Path

from cnnav.config import ExperimentConfig
from cnnav.connect import RobotSpec
from cnnav.errors import CnnavError
from cnnav.evaluation import POLICY_ORDER
from cnnav.jobs.report import TABLE4_POLICIES, CompareSummary, LearnedSeed, write_report
from cnnav.jobs.test import EpisodeResult, EpisodeSpec, run_episode
from cnnav.model.policies import POLICIES
from cnnav.modelfile import load_model, resolve_model_path
from cnnav.recording.trajectory import TrajectoryRecorder
from cnnav.robot.placement import load_placed_arena
from cnnav.runs import Run

#: the compared policies that test a learned model (they wait for their seed's learning run),
#: and those that start fresh (they run at once)
MODEL_POLICIES = tuple(p for p in POLICY_ORDER if POLICIES[p].uses_model)
FRESH_POLICIES = tuple(p for p in POLICY_ORDER if not POLICIES[p].uses_model)


# --------------------------------------------------------------------------- worker tasks
def _worker_init() -> None:
    """Workers ignore Ctrl-C except inside a phase loop (which then stops after its current
    action), so a Ctrl-C never breaks a worker while it writes results; the parent stops."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

def _learn_task(config: ExperimentConfig, out: str, log: bool,
                robot: RobotSpec | None) -> LearnedSeed:
    from cnnav.jobs.learn import run_learn

    path, summary = run_learn(config, Path(out), log=log, robot=robot)
    return LearnedSeed(model=str(path / "model.json"), summary=summary)


def _episode_task(config: ExperimentConfig, spec: EpisodeSpec, keep_traj: bool,
                  robot: RobotSpec | None) -> tuple[EpisodeResult, TrajectoryRecorder | None]:
    """The episode's result, and its trajectory if ``keep_traj`` (for the figures)."""
    result, traj = run_episode(config, spec, robot=robot)
    if result.error is not None:
        raise CnnavError(f"{spec.policy} {spec.sequence_name}: the robot's link was lost")
    return result, traj if keep_traj else None


# --------------------------------------------------------------------------- the plan
def episode_specs(config: ExperimentConfig, seed: int, model: str | None,
                  policies=POLICY_ORDER) -> list[EpisodeSpec]:
    """The episodes of one seed (Tables 2-3 sequences, then Table 4 headings)."""
    specs = []
    arena2 = load_placed_arena(config.test.second_arena, config.robot.body)
    for policy in policies:
        m = model if POLICIES[policy].uses_model else None
        for name, ids in config.test.sequences.items():
            specs.append(EpisodeSpec(policy=policy, sequence_name=name, sequence=ids,
                                     arena=config.arena, seed=seed, model=m,
                                     max_actions=config.test.max_actions))
        if policy in TABLE4_POLICIES:
            for h in config.test.headings_deg:
                specs.append(EpisodeSpec(policy=policy, sequence_name="table4",
                                         sequence=arena2.default_sequence(),
                                         arena=config.test.second_arena, seed=seed,
                                         heading_deg=float(h), model=m,
                                         max_actions=config.test.max_actions))
    return specs


class _Inline:
    """An executor that runs each task at once, in this process (one real robot)."""

    def submit(self, fn, *args):
        fut: cf.Future = cf.Future()
        fut.set_result(fn(*args))
        return fut

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def run_compare(config: ExperimentConfig, *, model: Path | None = None, seeds: int = 5,
                jobs: int | None = None, out: Path | None = None, log: bool = False,
                progress=None, robot: RobotSpec | None = None) -> tuple[Path, CompareSummary]:
    """Learn (unless ``model``), test, tabulate and plot; returns the run dir and summary.

    On a real robot (``robot`` p3at or mobilesim) everything runs one after the other in
    this process, on the one robot."""
    if seeds < 1:
        raise CnnavError(f"--seeds: must be at least 1 (got {seeds})")
    jobs = jobs or os.cpu_count() or 1
    if jobs < 1:
        raise CnnavError(f"--jobs: must be at least 1 (got {jobs})")
    model_path = None
    if model is not None:
        model_path = str(resolve_model_path(model))
        load_model(model_path, config)
    seed_list = [config.seed + i for i in range(seeds)]
    # work estimate: a learning run ~ max_actions, an episode ~ its cap / 4
    learn_units = config.learning.max_actions
    ep_units = max(1, config.test.max_actions // 4)
    # a real robot is one: run everything in this process, one task after the other
    inline = (robot is not None and not robot.simulated) or jobs == 1
    with Run.create(config, "compare", out, seeds=seed_list, model=model_path,
                    robot=(robot or RobotSpec()).kind) as run:
        episodes: list[EpisodeResult] = []
        trajectories: dict[tuple[str, str], TrajectoryRecorder] = {}
        learned: dict[int, LearnedSeed] = {}
        failure: CnnavError | None = None
        pool_cm = _Inline() if inline else cf.ProcessPoolExecutor(
            max_workers=jobs, mp_context=mp.get_context("spawn"), initializer=_worker_init)
        with pool_cm as pool:
            pending: dict[cf.Future, tuple] = {}
            done = {"units": 0}
            n_eps = len(episode_specs(config, seed_list[0], model_path))
            total = len(seed_list) * n_eps * ep_units + (
                0 if model_path else len(seed_list) * learn_units)

            def submit(kind, seed, units, fn, *args):
                pending[pool.submit(fn, *args)] = (kind, seed, units)
                if inline:  # the task already ran: take its result now
                    drain()

            def submit_episodes(seed, policies, m):
                for spec in episode_specs(config, seed, m, policies):
                    keep = seed == seed_list[0] and spec.sequence_name in ("P0", "table4") and (
                        spec.heading_deg in (None, config.test.headings_deg[0]))
                    submit("episode", seed, ep_units, _episode_task,
                           config.model_copy(update={"seed": seed}), spec, keep, robot)

            def drain():
                finished, _ = cf.wait(list(pending), return_when=cf.FIRST_COMPLETED)
                for fut in finished:
                    kind, seed, units = pending.pop(fut)
                    res = fut.result()
                    done["units"] += units
                    if progress:
                        progress(done["units"], total, f"{kind} seed {seed}")
                    if kind == "learn":
                        learned[seed] = res
                        submit_episodes(seed, MODEL_POLICIES, res.model)
                    else:
                        result, traj = res
                        episodes.append(result)
                        if traj is not None:
                            trajectories[(result.spec.policy, result.spec.sequence_name)] = traj

            if progress:
                progress(0, total, "starting")
            try:
                for seed in seed_list:
                    if model_path is None:
                        cfg = config.model_copy(update={"seed": seed})
                        submit("learn", seed, learn_units, _learn_task, cfg,
                               str(run.path / "learn" / f"seed-{seed}"), log, robot)
                        submit_episodes(seed, FRESH_POLICIES, None)
                    else:
                        submit_episodes(seed, POLICY_ORDER, model_path)
                while pending:
                    drain()
            except KeyboardInterrupt:
                for fut in pending:
                    fut.cancel()
                run.status = "interrupted"
            except CnnavError as exc:  # a lost robot link: keep what was done, then report
                for fut in pending:
                    fut.cancel()
                run.status, failure = "failed", exc
        summary = write_report(run.path, config, episodes, trajectories, learned, seed_list,
                               model_path)
        summary = replace(summary, interrupted=run.status == "interrupted")
    if failure is not None:
        raise CnnavError(*failure.problems, f"partial results are saved in {run.path}")
    return run.path, summary

