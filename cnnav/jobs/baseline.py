"""``cnnav baseline train ppo``: one seeded PPO training run (:func:`cnnav.rl.baseline.train_ppo`)
into a fresh run directory: ``model.zip`` (Stable-Baselines3), ``curves.json`` and
``curves.png`` (targets and contact events per window, episode returns), ``summary.json``
(budget, actions, training wall time, ...), the manifest and the resolved config."""

from __future__ import annotations

from pathlib import Path

from cnnav.config import ExperimentConfig
from cnnav.rl.baseline import PPOOutcome, budget, check_baselines, train_ppo
from cnnav.runs import Run, atomic_write_bytes, atomic_write_json


def write_baseline(run_dir: Path, config: ExperimentConfig, outcome: PPOOutcome,
                   figures: bool = True) -> dict:
    """A training run's files; returns its summary."""
    atomic_write_bytes(run_dir / "model.zip", outcome.model_zip)
    curves = outcome.curves.to_json()
    atomic_write_json(run_dir / "curves.json", curves)
    summary = outcome.summary(config)
    if figures:
        from cnnav.draw.baseline import plot_baseline_curves

        plot_baseline_curves(curves, run_dir / "curves.png",
                             f"PPO, seed {outcome.seed}: {outcome.actions} actions, "
                             f"{summary['targets_found']} targets, "
                             f"{outcome.wall_s:.0f} s of training")
    atomic_write_json(run_dir / "summary.json", summary)
    return summary


def run_baseline_train(config: ExperimentConfig, name: str, steps: int | None = None,
                       out: Path | None = None, progress=None) -> tuple[Path, dict]:
    """Train the baseline ``name`` (ppo) with ``config.seed`` into a fresh run directory."""
    check_baselines([name])
    budget(config, steps)  # a bad --steps before anything is made
    with Run.create(config, "baseline", out, baseline=name, steps=steps) as run:
        outcome = train_ppo(config, steps, progress=progress)
        summary = write_baseline(run.path, config, outcome)
    return run.path, summary
