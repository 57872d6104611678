"""Test-phase figures: trajectories (Figs. 8-9), the moving target (Fig. 10), the pattern
sequence (Fig. 11)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from cnnav.draw.arena import draw_arena
from cnnav.draw.common import draw_pattern, save_png

POLICY_COLOURS = {"random": "tab:purple", "fixed": "tab:orange", "learned": "tab:blue",
                  "ppo": "tab:green"}


def draw_path(ax, arena, traj, result, colour=None) -> None:
    """``result``: an :class:`~cnnav.jobs.test.EpisodeResult`. Arena, the robot's path, collisions (red x), where targets were found, the target's path
    when it moved."""
    draw_arena(ax, arena)
    path = np.array(traj.path)
    c = colour or POLICY_COLOURS.get(result.spec.policy, "tab:blue")
    ax.plot(path[:, 0], path[:, 1], "-", color=c, lw=1.2, zorder=5, label="robot")
    ax.plot(path[-1, 0], path[-1, 1], "o", color=c, ms=5, zorder=6)
    if traj.collisions:
        col = np.array(traj.collisions)
        ax.plot(col[:, 0], col[:, 1], "x", color="red", ms=5, mew=1.2, zorder=6,
                label=f"collisions ({len(col)})")
    if result.moving:
        tp = np.array([p for p in traj.target_path if p is not None])
        if len(tp):
            ax.plot(tp[:, 0], tp[:, 1], "^-", color="tab:red", ms=3, lw=0.8, zorder=5,
                    label="target")
    status = "finished" if result.finished else f"UNFINISHED ({result.stop_reason})"
    ax.set_title(f"{result.spec.policy}: {result.actions} actions, {result.collisions} "
                 f"collisions, {status}", fontsize=9)


def plot_trajectory(arena, traj, result, path: Path) -> Path:
    b = arena.bounds
    fig = Figure(figsize=(1.0 + 1.2 * b.width, 0.8 + 1.2 * b.height))
    ax = fig.subplots()
    draw_path(ax, arena, traj, result)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    seq = " ".join(str(i) for i in result.spec.sequence)
    fig.suptitle(f"{arena.name}, sequence {result.spec.sequence_name} ({seq})", fontsize=10)
    return save_png(fig, path)


def plot_panel(arena, episodes, path: Path, title: str) -> Path:
    """One trajectory per policy side by side (Fig. 8 / Fig. 9)."""
    b = arena.bounds
    n = len(episodes)
    fig = Figure(figsize=(n * (0.6 + 0.95 * b.width), 0.9 + 0.95 * b.height))
    axes = fig.subplots(1, n, squeeze=False)
    for ax, (result, traj) in zip(axes[0], episodes, strict=True):
        draw_path(ax, arena, traj, result)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return save_png(fig, path)


def plot_distance(traj, result, path: Path) -> Path:
    """Robot-target distance over the actions (Fig. 10(b))."""
    d = np.array([np.nan if v is None else v for v in traj.distance])
    fig = Figure(figsize=(7, 3))
    ax = fig.subplots()
    ax.plot(np.arange(len(d)), d, color="tab:red")
    ax.set_xlabel("action")
    ax.set_ylabel("robot-target distance [m]")
    caught = (f"caught after {result.caught_at} actions" if result.caught
              else "not caught")
    ax.set_title(f"Moving target: {caught}")
    ax.grid(alpha=0.3)
    return save_png(fig, path)


def plot_pattern_sequence(runs: list[dict], path: Path, most: int = 30) -> Path:
    """The patterns used along a trajectory, in order (Fig. 11): tiles and their weights."""
    shown = runs[:most]
    cols = min(10, len(shown))
    rows = math.ceil(len(shown) / cols)
    fig = Figure(figsize=(1.15 * cols, 2.5 * rows))
    axes = fig.subplots(2 * rows, cols, squeeze=False,
                        gridspec_kw={"height_ratios": [1, 0.8] * rows})
    for i in range(rows * cols):
        r, c = divmod(i, cols)
        tile, bars = axes[2 * r, c], axes[2 * r + 1, c]
        if i >= len(shown):
            tile.axis("off")
            bars.axis("off")
            continue
        run = shown[i]
        draw_pattern(tile, run["code"], title=f"#{i + 1} {run['code']}\nsteps {run['start']}"
                     f"+{run['length']}")
        bars.bar([0, 1, 2], run["k"], color=["tab:blue", "tab:red", "tab:green"])
        bars.set_ylim(0, 1)
        bars.set_xticks([0, 1, 2], ["o", "a", "p"], fontsize=7)
        bars.tick_params(axis="y", labelsize=6)
    more = f" (first {most} of {len(runs)})" if len(runs) > most else ""
    fig.suptitle(f"Patterns along the trajectory{more}; bars: k_o, k_a, k_p", fontsize=9)
    fig.tight_layout()
    return save_png(fig, path)
