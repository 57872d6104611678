"""Speed of the simulated world alone: random actions, each an ``act`` then a ``sense``."""

from __future__ import annotations

import time

import numpy as np

from cnnav.config import ExperimentConfig
from cnnav.robot.interface import Action
from cnnav.robot.sim import SimRobot
from cnnav.robot.targets import random_target_order


def bench_world(config: ExperimentConfig, n_actions: int = 2000, seed: int = 0) -> dict:
    """Time ``n_actions`` random actions in the config's arena, as the learning loop drives it:
    each ``act(Action(rotation ~ U(-max_turn, max_turn) [deg], forward_m [m]))`` then
    ``sense()``, with an endless random target sequence. Building the world is not timed.

    Returns ``world_actions_per_s`` [1/s], ``seconds`` [s] of wall time, ``n_actions``,
    ``substeps_per_action`` (physics steps, mean), ``collisions`` and ``targets_found``.
    """
    rng = np.random.default_rng(seed)
    robot = SimRobot.from_config(config)
    ids = tuple(t.id for t in robot.arena.targets)
    reading = robot.reset(rng=rng, targets=random_target_order(ids, rng))
    max_turn, forward = config.behaviours.max_turn_deg, config.behaviours.forward_m
    turns = rng.uniform(-max_turn, max_turn, n_actions).tolist()
    collisions = found = 0
    t0 = time.perf_counter()
    for turn in turns:
        robot.act(Action(turn, forward))
        reading = robot.sense()
        collisions += reading.collided
        found += len(reading.targets_found)
    seconds = time.perf_counter() - t0
    robot.close()
    return {
        "world_actions_per_s": n_actions / seconds if seconds > 0 else float("inf"),
        "seconds": seconds,
        "n_actions": n_actions,
        "substeps_per_action": reading.time_s / config.sim.substep_s / max(n_actions, 1),
        "collisions": collisions,
        "targets_found": found,
    }
