"""``cnnav baseline train sac|ppo|...``: one seeded training run of a deep-RL baseline
(:func:`cnnav.rl.baseline.train_baseline`) into a fresh run directory: ``model.zip``
(Stable-Baselines3), ``curves.json`` and ``curves.png`` (targets and contact events per window,
episode returns), ``summary.json`` (budget, actions, training wall time and where it went, the
reward, action and observation, every hyperparameter as the model holds it), the manifest and
the resolved config."""

from __future__ import annotations

from pathlib import Path

from cnnav.config import ExperimentConfig
from cnnav.evaluation import SB3_BASELINES
from cnnav.rl.baseline import VARIANTS, BaselineOutcome, budget, check_baselines, train_baseline
from cnnav.runs import Run, atomic_write_bytes, atomic_write_json


def write_baseline(run_dir: Path, config: ExperimentConfig, outcome: BaselineOutcome,
                   figures: bool = True) -> dict:
    """A training run's files; returns its summary."""
    atomic_write_bytes(run_dir / "model.zip", outcome.model_zip)
    curves = outcome.curves.to_json()
    atomic_write_json(run_dir / "curves.json", curves)
    summary = outcome.summary(config)
    if figures:
        from cnnav.draw.baseline import plot_baseline_curves

        v = VARIANTS[outcome.name]
        plot_baseline_curves(curves, run_dir / "curves.png",
                             f"{outcome.name} ({v.algo.upper()}, reward {v.reward_of(config)}), "
                             f"seed {outcome.seed}: {outcome.actions} actions, "
                             f"{summary['targets_found']} targets, "
                             f"{outcome.wall_s:.0f} s of training")
    atomic_write_json(run_dir / "summary.json", summary)
    return summary


def run_baseline_train(config: ExperimentConfig, name: str, steps: int | None = None,
                       out: Path | None = None, progress=None) -> tuple[Path, dict]:
    """Train the baseline ``name`` with ``config.seed`` into a fresh run directory."""
    check_baselines([name], SB3_BASELINES, "baseline")
    budget(config, steps)  # a bad --steps before anything is made
    with Run.create(config, "baseline", out, baseline=name, steps=steps) as run:
        outcome = train_baseline(config, name, steps, progress=progress)
        summary = write_baseline(run.path, config, outcome)
    return run.path, summary
