"""Test-phase figures: trajectories (Figs. 8-9), the moving target (Fig. 10), the pattern
sequence (Fig. 11)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from cnnav.draw.arena import TARGET, arena_scale, draw_arena
from cnnav.draw.common import draw_pattern, save_png

POLICY_COLOURS = {"random": "tab:purple", "fixed": "tab:orange", "learned": "tab:blue",
                  "ceiling": "tab:gray", "oracle": "tab:olive", "learned-task": "tab:cyan",
                  "sac": "tab:red", "sac-drf": "tab:pink", "sac-weights": "tab:brown",
                  "sac-pose": "black", "ppo": "tab:green", "ppo-drf": "yellowgreen",
                  "ppo-weights": "darkgreen"}
POLICY_COLOURS.update({k + "-stoch": v for k, v in list(POLICY_COLOURS.items())
                       if k.startswith(("sac", "ppo"))})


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
                    label="the moving target's path")
    status = "finished" if result.finished else f"UNFINISHED ({result.stop_reason})"
    ax.set_title(f"{result.spec.policy}: {result.actions} actions, {result.collisions} "
                 f"collisions, {status}", fontsize=9)


def key_handles(colour: str = "dimgrey") -> list[Line2D]:
    """Legend entries of the symbols :func:`draw_path` and the arena draw: start, targets,
    collisions, end (``colour``: the end's and the path's; a panel of policies: grey)."""
    return [
        Line2D([], [], ls="", marker="+", ms=10, mew=2, color="black", label="start"),
        Line2D([], [], ls="", marker="o", ms=13, mfc=(*to_rgb(TARGET), 0.18), mec=TARGET,
               label="target (its number)"),
        Line2D([], [], ls="", marker="x", ms=6, mew=1.2, color="red",
               label="collision (contact event)"),
        Line2D([], [], ls="", marker="o", ms=5, color=colour, label="end"),
        Line2D([], [], color=colour, lw=1.2, label="path"),
    ]


def plot_trajectory(arena, traj, result, path: Path) -> Path:
    b = arena.bounds
    k = arena_scale(arena, 1.2)
    fig = Figure(figsize=(1.0 + k * b.width, 0.8 + k * b.height))
    ax = fig.subplots()
    draw_path(ax, arena, traj, result)
    handles = key_handles(POLICY_COLOURS.get(result.spec.policy, "tab:blue"))
    handles += [h for h, label in zip(*ax.get_legend_handles_labels(), strict=True)
                if label not in ("robot",) and not label.startswith("collisions")]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
              frameon=False)
    seq = " ".join(str(i) for i in result.spec.sequence)
    fig.suptitle(f"{arena.name}, sequence {result.spec.sequence_name} ({seq})", fontsize=10)
    return save_png(fig, path)


def panel_figure(arena, episodes, title: str) -> Figure:
    """One trajectory per policy side by side (Fig. 8 / Fig. 9), one key below them."""
    b = arena.bounds
    n = len(episodes)
    k = arena_scale(arena, 0.95)
    fig = Figure(figsize=(n * (0.6 + k * b.width), 1.3 + k * b.height))
    axes = fig.subplots(1, n, squeeze=False)
    for ax, (result, traj) in zip(axes[0], episodes, strict=True):
        draw_path(ax, arena, traj, result)
    fig.suptitle(title, fontsize=11)
    fig.legend(handles=key_handles(), loc="lower center", ncol=5, fontsize=9, frameon=False)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    return fig


def plot_panel(arena, episodes, path: Path, title: str) -> Path:
    """:func:`panel_figure` as a PNG at ``path`` (laid out by its tight_layout: saved at its
    size, without a second, cropping drawing pass)."""
    return save_png(panel_figure(arena, episodes, title), path, bbox_inches=None)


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


#: colours of the weight bars k_o, k_a, k_p
WEIGHT_COLOURS = ("tab:blue", "tab:red", "tab:green")


def _actions_text(start: int, length: int) -> str:
    return f"action {start}" if length == 1 else f"actions {start}-{start + length - 1}"


def pattern_sequence_figure(runs: list[dict], most: int = 30, cols: int = 5) -> Figure:
    """The patterns used along a trajectory, in order (Fig. 11): per run of one pattern
    (``runs``: dicts of ``code``, ``start``, ``length``, ``k``), its 4x4 tile with the bars
    of its weights k_o, k_a, k_p right beside it, and which actions it drove."""
    shown = runs[:most]
    cols = max(1, min(cols, len(shown)))
    rows = max(1, math.ceil(len(shown) / cols))
    fig = Figure(figsize=(2.4 * cols, 1.5 * rows + 0.6), layout="constrained")
    # one framed subfigure per pattern: its bars sit with its tile, apart from the next one
    cells = np.asarray(fig.subfigures(rows, cols, squeeze=False, wspace=0.08, hspace=0.04))
    for i, sub in enumerate(cells.ravel()):
        if i >= len(shown):
            continue
        run = shown[i]
        sub.set_facecolor("#f2f2f2")
        tile, bars = sub.subplots(1, 2, width_ratios=[1, 0.9], gridspec_kw={"wspace": 0.0})
        draw_pattern(tile, run["code"])
        sub.suptitle(f"#{i + 1}  code {run['code']}", fontsize=7)
        tile.set_xlabel(_actions_text(run["start"], run["length"]), fontsize=7)
        bars.bar([0, 1, 2], run["k"], color=WEIGHT_COLOURS)
        bars.set_ylim(0, 1)
        bars.set_xticks([0, 1, 2], ["k_o", "k_a", "k_p"], fontsize=6)
        bars.set_yticks([0, 0.5, 1], [])
        bars.grid(alpha=0.3, axis="y")
        bars.set_box_aspect(1.0)
    more = f" (the first {most} of {len(runs)})" if len(runs) > most else ""
    fig.suptitle(f"Patterns along the trajectory, in order{more}: each RD-CNN pattern "
                 "(black: +1)\nbeside the weights it gave the behaviours (bars from 0 to 1; "
                 "k_o optomotor, k_a obstacle avoidance, k_p phonotaxis), under it the actions "
                 "it drove", fontsize=8)
    return fig


def plot_pattern_sequence(runs: list[dict], path: Path, most: int = 30) -> Path:
    """:func:`pattern_sequence_figure` as a PNG at ``path``."""
    return save_png(pattern_sequence_figure(runs, most), path)
