"""``cnnav learn``: the learning phase (SPEC §5) on the simulated robot, into a fresh run.

Targets appear one after another in a seeded random order until a stop rule (mean sigma over
the last window, targets found, or ``learning.max_actions``). The run directory receives
``model.json``, ``state.json`` (to ``--resume``), the learning-curve PNGs, ``curves.csv``,
``log.mcap`` and ``summary.json``. Ctrl-C stops cleanly: everything done so far is written
and the manifest says ``interrupted``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from cnnav.config import ExperimentConfig, load_config
from cnnav.connect import RobotSpec, make_robot
from cnnav.errors import ConfigError, located
from cnnav.jobs.common import open_log
from cnnav.model.controller import Controller
from cnnav.model.policies import LearnedPolicy
from cnnav.modelfile import check_model, load_model, save_model
from cnnav.phases import LearningStop, Phase, PhaseResult
from cnnav.recording.curves import CurveRecorder, Curves
from cnnav.robot.interface import Pose
from cnnav.robot.placement import load_placed_arena
from cnnav.robot.targets import random_target_order
from cnnav.runs import Run, atomic_write_json, atomic_write_text

STATE_FORMAT = "cnnav-learn-state"


def _curves_csv(c: Curves) -> str:
    w = c.windows(100)
    lines = ["start,actions,new_patterns,targets,collisions,mean_rf,mean_sigma"]
    for i in range(len(w["start"])):
        lines.append(f"{w['start'][i]},{w['actions'][i]},{w['new_patterns'][i]},{w['targets'][i]},"
                     f"{w['collisions'][i]},{w['mean_rf'][i]:.6g},{w['mean_sigma'][i]:.6g}")
    return "\n".join(lines) + "\n"


def load_resume(run_dir: Path, overrides: list[str]) -> tuple[ExperimentConfig, object, dict]:
    """Config, model and state of a learn run to continue."""
    run_dir = Path(run_dir)
    for name in ("config.yaml", "model.json", "state.json"):
        if not (run_dir / name).exists():
            raise ConfigError(located(run_dir, None, f"not a resumable learn run (no {name})"))
    config = load_config(run_dir / "config.yaml", overrides)
    model = load_model(run_dir / "model.json")
    check_model(model, config, run_dir / "model.json",
                hint="--resume continues with the run's own config.yaml: --set must leave "
                "these sections as they are")
    try:
        state = json.loads((run_dir / "state.json").read_text())
    except json.JSONDecodeError as exc:
        raise ConfigError(located(run_dir / "state.json", None, f"not valid JSON: {exc.msg}")) from None
    if state.get("format") != STATE_FORMAT:
        raise ConfigError(located(run_dir / "state.json", "format", "not a cnnav learn state"))
    return config, model, state


def run_learn(config: ExperimentConfig, out: Path | None = None, resume: Path | None = None,
              resume_overrides: list[str] | None = None, progress=None,
              log: bool = True, robot: RobotSpec | None = None) -> tuple[Path, dict]:
    """Run the learning phase (on the simulator unless ``robot`` says otherwise); returns the
    run directory and the summary."""
    model, state = None, None
    if resume is not None:
        config, model, state = load_resume(resume, resume_overrides or [])
    arena = load_placed_arena(config.arena, config.robot.body)
    rng = np.random.default_rng(config.seed)
    first_step, prev = 0, {"targets_found": 0, "collisions": 0}
    pose = None
    if state is not None:
        rng.bit_generator.state = state["rng"]
        first_step = int(state["step"])
        prev = {"targets_found": int(state["targets_found"]), "collisions": int(state["collisions"])}
        pose = Pose(**state["pose"])
    remaining = config.learning.max_actions - first_step
    if remaining <= 0:
        raise ConfigError(located(resume, "learning.max_actions",
                                  f"the run already did {first_step} actions; raise it with "
                                  "--set learning.max_actions=N to continue"))
    extra = {"resumed_from": str(resume) if resume else None, "first_step": first_step,
             "robot": (robot or RobotSpec()).kind}
    # connect first: a robot that cannot be reached leaves no run directory behind
    with make_robot(robot, config, arena) as bot, Run.create(config, "learn", out, **extra) as run:
        controller = Controller(config, rng, LearnedPolicy(model), learning=True)
        if state is not None:
            controller.step = first_step
        curves = CurveRecorder()
        recorders = [curves]
        if log:
            recorders.append(open_log(run.path / "log.mcap", config, arena,
                                      {"phase": "learn", **extra}))
        ids = tuple(t.id for t in arena.targets)
        targets = random_target_order(ids, rng)
        if state is not None and state.get("active_target") is not None:
            targets = _prepend(state["active_target"], targets)
        t0 = time.perf_counter()
        reading = bot.reset(rng=rng, pose=pose, targets=targets)
        stop = LearningStop(config.learning, prev["targets_found"])
        try:
            result = Phase(bot, controller, "learn", remaining, recorders, stop=stop,
                           progress=progress, first_step=first_step).run(reading)
        finally:
            for r in recorders:
                r.close()
        wall = time.perf_counter() - t0
        summary = _write_results(run, config, controller, curves.curves(), result, rng, prev,
                                 first_step, wall, stop.mean_sigma)
        if result.interrupted:
            run.status = "interrupted"
        if result.error is not None:
            run.status = "failed"
    if result.error is not None:
        raise type(result.error)(*result.error.problems,
                                 f"what was done is saved in {run.path}") from None
    return run.path, summary


def _prepend(first, rest):
    yield first
    yield from rest


def _write_results(run, config, controller, curves: Curves, result: PhaseResult, rng, prev,
                   first_step, wall, mean_sigma: float) -> dict:
    from cnnav.draw.learning import plot_learning

    save_model(controller.model(), run.path / "model.json")
    last = result.last_reading
    state = {
        "format": STATE_FORMAT,
        "version": 1,
        "step": first_step + result.actions,
        "targets_found": prev["targets_found"] + len(result.targets_found),
        "collisions": prev["collisions"] + result.collisions,
        "pose": {"x": last.pose.x, "y": last.pose.y, "theta_deg": last.pose.theta_deg},
        "active_target": last.active_target,
        "rng": rng.bit_generator.state,
    }
    atomic_write_json(run.path / "state.json", state)
    atomic_write_text(run.path / "curves.csv", _curves_csv(curves))
    figures = [p.name for p in plot_learning(curves, run.path)]
    w = curves.windows(1000)
    summary = {
        "seed": config.seed,
        "actions": result.actions,
        "total_actions": first_step + result.actions,
        "targets_found": len(result.targets_found),
        "total_targets_found": state["targets_found"],
        "collisions": result.collisions,
        "patterns": len(controller.patterns),
        "stop_reason": result.stop_reason,
        # what the sigma stop rule saw: the used patterns' sigma after their decay
        "mean_sigma_last_window": mean_sigma if np.isfinite(mean_sigma) else None,
        "per_1000_actions": [
            {"start": int(w["start"][i]), "actions": int(w["actions"][i]),
             "targets": int(w["targets"][i]), "collisions": int(w["collisions"][i]),
             "mean_rf": float(w["mean_rf"][i]), "new_patterns": int(w["new_patterns"][i])}
            for i in range(len(w["start"]))
        ],
        "wall_s": wall,
        "actions_per_s": result.actions / wall if wall > 0 else None,
        "figures": figures,
    }
    atomic_write_json(run.path / "summary.json", summary)
    return summary
