"""Seconds per action over the P3-AT link against the emulated MobileSim, in real time."""

from __future__ import annotations

import time

import numpy as np

from cnnav.arena import Arena, parse_arena
from cnnav.config import ExperimentConfig
from cnnav.robot.interface import Action, wrap_deg


def open_floor(size_m: float = 16.0) -> Arena:
    """An empty square room of ``size_m`` [m], the robot starting in its middle facing +x."""
    half = size_m / 2
    return parse_arena(
        {
            "bounds": {"xmin": 0, "ymin": 0, "xmax": size_m, "ymax": size_m},
            "walls": [{"points": [[0, 0], [size_m, 0], [size_m, size_m], [0, size_m]],
                       "closed": True}],
            "targets": [{"id": 1, "x": 1.0, "y": 1.0}],
            "starts": {"S": {"x": half, "y": half, "theta_deg": 0.0}},
        },
        "open_floor.yaml",
    )  # fmt: skip


def bench_link(
    config: ExperimentConfig, n_actions: int = 30, seed: int = 0, speed: float = 1.0
) -> dict:
    """Drive ``n_actions`` actions (rotation ~ U(-max_turn, max_turn) [deg], then
    ``behaviours.forward_m``) through the real link code against ``Emulator(profile=
    "mobilesim", speed=speed)`` on an open floor (back to its middle every 10 actions), and
    measure each against the emulator's true pose.

    Returns ``link_s_per_action`` (mean wall time of ``act`` [s]), ``link_max_s`` [s],
    ``link_heading_err_deg`` and ``link_distance_err_mm`` (the largest |error| of the rotation
    [deg] and of the distance driven [mm]) and ``n_actions``.
    """
    from cnnav.p3at import open_robot
    from cnnav.p3at.emulator import Emulator

    arena = open_floor()
    rng = np.random.default_rng(seed)
    max_turn, forward = config.behaviours.max_turn_deg, config.behaviours.forward_m
    walls, turns, dists = [], [], []
    with Emulator(config, arena, profile="mobilesim", speed=speed, seed=seed) as emu:
        host = f"127.0.0.1:{emu.serve_tcp(0)}"
        with open_robot("mobilesim", config, arena, host=host) as robot:
            for k in range(n_actions):
                if k % 10 == 0:
                    robot.reset(rng=rng)
                rot = float(rng.uniform(-max_turn, max_turn))
                before = emu.snapshot().pose
                t0 = time.perf_counter()
                robot.act(Action(rot, forward))
                walls.append(time.perf_counter() - t0)
                after = emu.snapshot().pose
                turns.append(abs(wrap_deg(after.theta_deg - before.theta_deg - rot)))
                dists.append(abs(after.distance_to(before.x, before.y) - forward) * 1000.0)
    return {
        "link_s_per_action": float(np.mean(walls)),
        "link_max_s": float(np.max(walls)),
        "link_heading_err_deg": float(np.max(turns)),
        "link_distance_err_mm": float(np.max(dists)),
        "n_actions": n_actions,
    }
