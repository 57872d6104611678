"""Fixtures of the robot tests: the default config, the shipped arenas, tiny test arenas."""

from __future__ import annotations

import numpy as np
import pytest

from cnnav.arena import Arena, parse_arena
from cnnav.config import ExperimentConfig
from cnnav.robot.sim import SimRobot


@pytest.fixture
def make_arena():
    """make_arena(**keys): a 20 x 20 m arena, no walls unless given, one far target (id 1),
    start S at (5, 5) heading 0; keyword arguments replace top-level keys."""

    def make(**overrides) -> Arena:
        data = {
            "bounds": {"xmin": -5, "ymin": -5, "xmax": 15, "ymax": 15},
            "walls": [],
            "targets": [{"id": 1, "x": 14, "y": 14}],
            "starts": {"S": {"x": 5, "y": 5, "theta_deg": 0}},
        }
        data.update(overrides)
        return parse_arena(data, "test-arena.yaml")

    return make


@pytest.fixture
def make_sim(config):
    """make_sim(arena, seed=0, config=None, **reset kwargs): a reset simulator."""
    robots = []

    def make(arena: Arena, seed: int = 0, cfg: ExperimentConfig | None = None, **reset) -> SimRobot:
        robot = SimRobot(cfg or config, arena)
        robot.reset(rng=np.random.default_rng(seed), **reset)
        robots.append(robot)
        return robot

    yield make
    for r in robots:
        r.close()
