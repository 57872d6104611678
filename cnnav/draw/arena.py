"""Pictures of arenas: walls, obstacles, numbered targets, start poses, the robot and its sonars."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle as CirclePatch
from matplotlib.patches import FancyArrow
from matplotlib.patches import Polygon as PolygonPatch

from cnnav.arena import Arena, Box, Circle, Polygon
from cnnav.config import ExperimentConfig
from cnnav.draw.common import save_png
from cnnav.robot.interface import Pose, Reading

WALL = "#37474f"
OBSTACLE = "#90a4ae"
TARGET = "#ef6c00"
ROBOT = "#1e88e5"
PAIR_COLOURS = {"L": "#2e7d32", "F": "#c62828", "R": "#6a1b9a"}
UNUSED = "#9e9e9e"
ARENA_DPI = 110  # the arena picture's own resolution (constrained layout, not cropped)
#: the longest side of the arena in a figure drawn to its scale [in]: a 600 m arena at 1.25
#: in/m was a 75,000-pixel figure (MemoryError); the shipped arenas stay at their scale
MAX_ARENA_INCHES = 24.0


def arena_scale(arena: Arena, per_m: float) -> float:
    """Inches per metre of a figure of ``arena``: ``per_m``, less for an arena whose longer
    side would be more than :data:`MAX_ARENA_INCHES`."""
    b = arena.bounds
    return min(per_m, MAX_ARENA_INCHES / max(b.width, b.height))


def _capsule_outline(a, b, r: float, n: int = 10) -> np.ndarray:
    """Outline (K, 2) [m] of the capsule of radius r around the segment a-b."""
    (ax, ay), (bx, by) = a, b
    t = math.atan2(by - ay, bx - ax)
    arc = np.linspace(-math.pi / 2, math.pi / 2, n)
    end_b = np.c_[bx + r * np.cos(t + arc), by + r * np.sin(t + arc)]
    end_a = np.c_[ax + r * np.cos(t + math.pi + arc), ay + r * np.sin(t + math.pi + arc)]
    return np.vstack([end_b, end_a])


def draw_arena(ax, arena: Arena) -> None:
    """Walls, obstacles, targets (numbered), start poses and the moving target's path."""
    b = arena.bounds
    for a, c, r in arena.wall_capsules():
        ax.add_patch(
            PolygonPatch(_capsule_outline(a, c, r), closed=True, fc=WALL, ec=WALL, lw=0.5, zorder=3)
        )
    for ob in arena.obstacles:
        if isinstance(ob, Circle):
            patch = CirclePatch((ob.x, ob.y), ob.r)
        elif isinstance(ob, Box):
            patch = PolygonPatch(ob.corners(), closed=True)
        else:
            assert isinstance(ob, Polygon)
            patch = PolygonPatch(ob.points, closed=True)
        patch.set(fc=OBSTACLE, ec=WALL, lw=1.0, hatch="///", zorder=3)
        ax.add_patch(patch)
    seq = arena.default_sequence()
    for t in arena.targets:
        ax.add_patch(CirclePatch((t.x, t.y), t.radius, fc=TARGET, ec=TARGET, alpha=0.18, zorder=2))
        ax.add_patch(
            CirclePatch((t.x, t.y), t.radius, fill=False, ec=TARGET, ls="--", lw=1.0, zorder=2)
        )
        ax.text(
            t.x,
            t.y,
            str(t.id),
            ha="center",
            va="center",
            fontsize=12,
            weight="bold",
            color=TARGET,
            zorder=4,
        )
    if arena.moving is not None and arena.moving.path:
        first = arena.target(seq[0])
        pts = np.array(
            [(first.x, first.y), *arena.moving.path]
            + ([arena.moving.path[0]] if arena.moving.loop else [])
        )
        ax.plot(pts[:, 0], pts[:, 1], ls=":", color=TARGET, lw=1.5, zorder=2)
        for (x0, y0), (x1, y1) in zip(pts[:-1], pts[1:], strict=True):
            ax.annotate(
                "",
                xy=((x0 + x1) / 2 + (x1 - x0) * 0.05, (y0 + y1) / 2 + (y1 - y0) * 0.05),
                xytext=((x0 + x1) / 2, (y0 + y1) / 2),
                arrowprops={"arrowstyle": "-|>", "color": TARGET, "lw": 1.2},
                zorder=2,
            )
    for label in arena.labels:
        ax.text(
            label.x,
            label.y,
            label.text,
            ha="center",
            va="center",
            fontsize=10,
            style="italic",
            color="#757575",
            zorder=1,
        )
    for name, st in arena.starts.items():
        ax.plot(st.x, st.y, marker="+", ms=10, mew=2, color="black", zorder=7)
        ax.text(
            st.x - 0.42,
            st.y - 0.42,
            name,
            ha="center",
            va="center",
            fontsize=12,
            weight="bold",
            zorder=7,
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "black", "lw": 0.8},
        )
    ax.set_xlim(b.xmin - 0.15, b.xmax + 0.15)
    ax.set_ylim(b.ymin - 0.15, b.ymax + 0.15)
    ax.set_aspect("equal")
    ax.grid(True, color="#e0e0e0", lw=0.6, zorder=0)
    ax.set_axisbelow(True)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def draw_robot(ax, pose: Pose, body: Sequence[Sequence[float]]) -> None:
    """The body polygon at ``pose`` with an arrow along the heading."""
    t = math.radians(pose.theta_deg)
    c, s = math.cos(t), math.sin(t)
    pts = [(pose.x + c * u - s * v, pose.y + s * u + c * v) for u, v in body]
    ax.add_patch(
        PolygonPatch(pts, closed=True, fc=ROBOT, ec="#0d47a1", lw=1.2, alpha=0.85, zorder=5)
    )
    length = max(u for u, _ in body) * 0.8
    ax.add_patch(
        FancyArrow(
            pose.x,
            pose.y,
            c * length,
            s * length,
            width=0.03,
            head_width=0.11,
            head_length=0.09,
            length_includes_head=True,
            color="white",
            zorder=6,
        )
    )


def draw_sonars(
    ax,
    config: ExperimentConfig,
    starts: np.ndarray,
    hits: np.ndarray,
    fractions: np.ndarray,
    reading: Reading | None = None,
) -> None:
    """Every sonar ray from its transducer to its first hit (a dot) or to max range; the rays
    of the L / F / R pairs coloured, the unused sonars grey; a legend with the pair ranges."""
    sonar = config.robot.sonar
    colour_of = {i: UNUSED for i in range(len(sonar.ring))}
    for key, pair in (("L", sonar.left), ("F", sonar.front), ("R", sonar.right)):
        for i in pair:
            colour_of[i] = PAIR_COLOURS[key]
    for k in range(len(starts)):
        colour = colour_of[k // sonar.rays]
        (x0, y0), (x1, y1) = starts[k], hits[k]
        ax.plot([x0, x1], [y0, y1], color=colour, lw=0.8, alpha=0.75, zorder=4)
        if fractions[k] < 1.0:
            ax.plot(x1, y1, "o", ms=3, color=colour, zorder=4)
    handles = []
    if reading is not None:
        for key, value in (("L", reading.d_left), ("F", reading.d_front), ("R", reading.d_right)):
            handles.append(
                Line2D([], [], color=PAIR_COLOURS[key], label=f"d_{key} = {value:.2f} m")
            )
        handles.append(Line2D([], [], color=UNUSED, label="unused sonars"))
        ax.legend(
            handles=handles,
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
            fontsize=9,
            title="sonar pairs",
            title_fontsize=9,
            frameon=False,
        )


def arena_figure(config: ExperimentConfig, arena: Arena, start: str | None = None) -> Figure:
    """A figure of ``arena`` with the robot at a start pose and its sonar rays (from the
    simulator at that pose)."""
    from cnnav.robot.sim import SimRobot

    pose = arena.start_pose(start)
    with SimRobot(config, arena) as robot:
        reading = robot.reset(rng=np.random.default_rng(config.seed), pose=pose, targets=[])
        starts, hits, fractions = robot.sonar_rays()
    b = arena.bounds
    k = arena_scale(arena, 1.25)
    fig = Figure(figsize=(2.2 + k * b.width, 0.9 + k * b.height), dpi=ARENA_DPI,
                 layout="constrained")
    ax = fig.add_subplot()
    draw_arena(ax, arena)
    draw_sonars(ax, config, starts, hits, fractions, reading)
    draw_robot(ax, pose, config.robot.body)
    seq = " \u2192 ".join(str(i) for i in arena.default_sequence())
    moving = " (moving)" if arena.moving is not None else ""
    ax.set_title(
        f"{arena.name}: {b.width:g} \u00d7 {b.height:g} m, targets {seq}{moving}", fontsize=11
    )
    return fig


def save_arena_png(
    config: ExperimentConfig, arena: Arena, path: str | Path, start: str | None = None
) -> Path:
    """Draw ``arena`` (see :func:`arena_figure`) into the PNG file ``path``."""
    return save_png(arena_figure(config, arena, start), path, dpi=ARENA_DPI, bbox_inches=None)
