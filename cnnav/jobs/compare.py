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
from pathlib import Path

from cnnav.arena import load_arena
from cnnav.config import ExperimentConfig
from cnnav.errors import CnnavError
from cnnav.evaluation import POLICY_ORDER
from cnnav.jobs.test import EpisodeSpec, run_episode
from cnnav.modelfile import load_model, resolve_model_path
from cnnav.runs import Run

TABLE4_POLICIES = ("fixed", "learned")


# --------------------------------------------------------------------------- worker tasks
def _learn_task(config: ExperimentConfig, out: str, log: bool) -> dict:
    from cnnav.jobs.learn import run_learn

    path, summary = run_learn(config, Path(out), log=log)
    return {"model": str(path / "model.json"), "summary": summary}


def _episode_task(config: ExperimentConfig, spec: EpisodeSpec, keep_traj: bool) -> dict:
    result, traj = run_episode(config, spec)
    if keep_traj:
        result["trajectory"] = {"path": traj.path, "collisions": traj.collisions,
                                "target_path": traj.target_path}
    return result


# --------------------------------------------------------------------------- the plan
def episode_specs(config: ExperimentConfig, seed: int, model: str | None,
                  policies=POLICY_ORDER) -> list[EpisodeSpec]:
    """The episodes of one seed (Tables 2-3 sequences, then Table 4 headings)."""
    specs = []
    arena2 = load_arena(config.test.second_arena, config.robot.body)
    for policy in policies:
        m = model if policy == "learned" else None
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


def run_compare(config: ExperimentConfig, *, model: Path | None = None, seeds: int = 5,
                jobs: int | None = None, out: Path | None = None, log: bool = False,
                progress=None) -> tuple[Path, dict]:
    """Learn (unless ``model``), test, tabulate and plot; returns the run dir and summary."""
    from cnnav.jobs.report import write_report

    if seeds < 1:
        raise CnnavError(f"--seeds: must be at least 1 (got {seeds})")
    jobs = jobs or os.cpu_count() or 1
    if jobs < 1:
        raise CnnavError(f"--jobs: must be at least 1 (got {jobs})")
    model_path = None
    if model is not None:
        model_path = str(resolve_model_path(model))
        load_model(model_path)
    seed_list = [config.seed + i for i in range(seeds)]
    # work estimate: a learning run ~ max_actions, an episode ~ its cap / 4
    learn_units = config.learning.max_actions
    ep_units = max(1, config.test.max_actions // 4)
    with Run.create(config, "compare", out, seeds=seed_list, model=model_path) as run:
        episodes: list[dict] = []
        learned: dict[int, dict] = {}
        ctx = mp.get_context("spawn")
        with cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            pending: dict[cf.Future, tuple] = {}

            def submit_episodes(seed, policies, m):
                for spec in episode_specs(config, seed, m, policies):
                    keep = seed == seed_list[0] and spec.sequence_name in ("P0", "table4") and (
                        spec.heading_deg in (None, config.test.headings_deg[0]))
                    fut = pool.submit(_episode_task, config.model_copy(update={"seed": seed}),
                                      spec, keep)
                    pending[fut] = ("episode", seed, ep_units)

            n_eps = len(episode_specs(config, seed_list[0], model_path))
            total = len(seed_list) * n_eps * ep_units + (
                0 if model_path else len(seed_list) * learn_units)
            if progress:
                progress(0, total, "starting")
            for seed in seed_list:
                if model_path is None:
                    cfg = config.model_copy(update={"seed": seed})
                    fut = pool.submit(_learn_task, cfg, str(run.path / "learn" / f"seed-{seed}"),
                                      log)
                    pending[fut] = ("learn", seed, learn_units)
                    submit_episodes(seed, ("random", "fixed"), None)
                else:
                    submit_episodes(seed, POLICY_ORDER, model_path)
            done_units = 0
            try:
                while pending:
                    finished, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                    for fut in finished:
                        kind, seed, units = pending.pop(fut)
                        res = fut.result()
                        done_units += units
                        if kind == "learn":
                            learned[seed] = res
                            submit_episodes(seed, ("learned",), res["model"])
                        else:
                            episodes.append(res)
                        if progress:
                            progress(done_units, total, f"{kind} seed {seed}")
            except KeyboardInterrupt:
                for fut in pending:
                    fut.cancel()
                run.status = "interrupted"
        summary = write_report(run.path, config, episodes, learned, seed_list, model_path)
        summary["interrupted"] = run.status == "interrupted"
    return run.path, summary

