"""Seconds per action over the P3-AT link against the emulated MobileSim, in real time."""

from __future__ import annotations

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

    Returns ``link_s_per_action`` (mean robot time of ``act`` [s]: SIPs x 0.1 s, the wall
    time at ``speed`` 1), ``link_max_s`` [s], ``link_heading_err_deg`` and
    ``link_distance_err_mm`` (the largest |error| of the rotation [deg] and of the distance
    driven [mm]), the link's own account (``link``: actions outside tolerance, blocked,
    oscillations, reversals, :meth:`cnnav.p3at.robot.P3atRobot.motion_summary`) and
    ``n_actions``.
    """
    from cnnav.p3at import open_robot
    from cnnav.p3at.emulator import Emulator

    arena = open_floor()
    rng = np.random.default_rng(seed)
    max_turn, forward = config.behaviours.max_turn_deg, config.behaviours.forward_m
    robot_s, turns, dists = [], [], []
    summary: dict = {}
    with Emulator(config, arena, profile="mobilesim", speed=speed, seed=seed) as emu:
        host = f"127.0.0.1:{emu.serve_tcp(0)}"
        with open_robot("mobilesim", config, arena, host=host) as robot:
            for k in range(n_actions):
                if k % 10 == 0:
                    if robot.tally.actions:
                        summary = _add(summary, robot.motion_summary())
                    robot.reset(rng=rng)
                rot = float(rng.uniform(-max_turn, max_turn))
                before, count = emu.snapshot().pose, robot.link.latest().count
                robot.act(Action(rot, forward))
                robot_s.append((robot.link.latest().count - count) * config.link.cycle_s)
                after = emu.snapshot().pose
                turns.append(abs(wrap_deg(after.theta_deg - before.theta_deg - rot)))
                dists.append(abs(after.distance_to(before.x, before.y) - forward) * 1000.0)
            summary = _add(summary, robot.motion_summary())
    return {
        "link_s_per_action": float(np.mean(robot_s)),
        "link_max_s": float(np.max(robot_s)),
        "link_heading_err_deg": float(np.max(turns)),
        "link_distance_err_mm": float(np.max(dists)),
        "link": summary,
        "n_actions": n_actions,
    }


def _add(total: dict, part: dict) -> dict:
    """Two motion summaries as one: counts added, largest errors the larger."""
    if not total:
        return dict(part)
    out = {k: total[k] + part[k] for k in total if not k.startswith(("largest", "s_per"))}
    for k in ("largest_heading_error_deg", "largest_distance_error_mm"):
        out[k] = max(total[k], part[k])
    n = out["actions"]
    out["s_per_action"] = (total["s_per_action"] * total["actions"]
                           + part["s_per_action"] * part["actions"]) / n
    return out


def bench_episode(config: ExperimentConfig, n_actions: int = 40, speed: float = 1.0) -> dict:
    """The issue 25 episode: ``cnnav test --robot mobilesim --sequence P0 --policy fixed
    --set test.max_actions=N`` in the config's arena against ``Emulator(profile="mobilesim",
    speed=speed)``; returns the link's account (``motion_summary``: s per action, outside
    tolerance, blocked, oscillations, reversals, largest errors) and the episode's counts."""
    from cnnav.connect import RobotSpec
    from cnnav.jobs.test import EpisodeSpec, run_episode
    from cnnav.p3at.emulator import Emulator
    from cnnav.robot.placement import load_placed_arena

    arena = load_placed_arena(config.arena, config.robot.body)
    spec = EpisodeSpec(policy="fixed", sequence_name="P0", sequence=config.test.sequences["P0"],
                       arena=config.arena, seed=config.seed, max_actions=n_actions)
    with Emulator(config, arena, profile="mobilesim", speed=speed, seed=config.seed) as emu:
        host = f"127.0.0.1:{emu.serve_tcp(0)}"
        result, _ = run_episode(config, spec, arena=arena,
                                robot=RobotSpec(kind="mobilesim", host=host))
    return {"link": result.link, "actions": result.actions, "collisions": result.collisions,
            "contact_actions": result.contact_actions, "wall_s": result.wall_s}
