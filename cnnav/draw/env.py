"""The Gymnasium environment's ``rgb_array`` frame: the arena, the path so far, the active
target and the robot (matplotlib's object API and the Agg canvas, no pyplot)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from cnnav.arena import Arena
from cnnav.config import ExperimentConfig
from cnnav.draw.arena import ROBOT, TARGET, arena_scale, draw_arena, draw_robot
from cnnav.robot.interface import Reading


def render_rgb(arena: Arena, config: ExperimentConfig, reading: Reading | None,
               path: Sequence[tuple[float, float]], dpi: int = 60) -> np.ndarray:
    """An (H, W, 3) uint8 frame of the arena with the robot at ``reading.pose`` (none before
    a reset), its ``path`` [m] and the active target ringed."""
    b = arena.bounds
    k = arena_scale(arena, 1.0)
    fig = Figure(figsize=(1.0 + k * b.width, 1.0 + k * b.height), dpi=dpi,
                 layout="constrained")
    ax = fig.add_subplot()
    draw_arena(ax, arena)
    if len(path) > 1:
        xy = np.asarray(path)
        ax.plot(xy[:, 0], xy[:, 1], color=ROBOT, lw=1.0, alpha=0.7, zorder=4)
    if reading is not None:
        if reading.target_xy is not None:
            r = arena.targets[0].radius if arena.targets else 0.3
            ax.add_patch(Circle(reading.target_xy, r, fc="none", ec=TARGET, lw=2.0, zorder=4))
        draw_robot(ax, reading.pose, config.robot.body)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
