"""Table 6's figures: the distribution of learned / fixed steps over a family's arenas, and a
contact sheet of the arenas framed by the outcome in each."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from cnnav.draw.arena import draw_arena, draw_robot
from cnnav.draw.common import save_png

#: the frame colour of an arena by the verdict on learned against fixed
VERDICT_COLOURS = {"better": "tab:green", "worse": "tab:red", "level": "tab:grey"}


def plot_lf(rows, summary, path: Path, family: str) -> Path:
    """A dot per arena (learned / fixed steps, log scale), coloured by the verdict, the
    median and its bootstrap interval; 1 marks the fixed weights."""
    done = [r for r in rows if r.lf is not None]
    fig = Figure(figsize=(8, 3.4))
    ax = fig.subplots()
    order = sorted(done, key=lambda r: r.lf)
    x = np.arange(len(order))
    ax.scatter(x, [r.lf for r in order], c=[VERDICT_COLOURS[r.verdict] for r in order], s=22,
               zorder=3)
    ax.axhline(1.0, color="k", lw=1, ls="--", label="fixed (L/F = 1)")
    if summary.median_lf is not None:
        ax.axhspan(summary.median_lf_lo, summary.median_lf_hi, color="tab:blue", alpha=0.15,
                   label=f"median {summary.median_lf:.2f}, 95 % bootstrap interval")
        ax.axhline(summary.median_lf, color="tab:blue", lw=1.5)
    ax.set_yscale("log")
    ax.set_xticks(x, [str(r.arena_seed) for r in order], rotation=90, fontsize=6)
    ax.set_xlabel("arena (seed), sorted by L/F")
    ax.set_ylabel("learned / fixed steps")
    handles = ax.get_legend_handles_labels()[0] + [
        Patch(color=c, label=f"learned {v} than fixed" if v != "level" else "level (CIs overlap)")
        for v, c in VERDICT_COLOURS.items()]
    ax.legend(handles=handles, fontsize=7, loc="upper left")
    ax.set_title(f"Table 6, {family} family: learned better in {summary.better:.0%}, worse in "
                 f"{summary.worse:.0%} of {summary.arenas} arenas", fontsize=9)
    ax.grid(alpha=0.3, axis="y")
    return save_png(fig, path)


def plot_contact_sheet(arenas, body, rows, path: Path, cols: int = 10) -> Path:
    """Every arena (``arenas``: an :class:`~cnnav.arena.Arena` per row), its start pose (the
    robot's ``body`` there) and targets, framed by its verdict and titled with its seed and
    L/F."""
    n = len(rows)
    cols = min(cols, n)
    nrows = math.ceil(n / cols)
    fig = Figure(figsize=(1.6 * cols, 1.7 * nrows + 0.4))
    axes = np.atleast_1d(fig.subplots(nrows, cols, squeeze=False)).ravel()
    for ax, r, arena in zip(axes, rows, arenas, strict=False):
        draw_arena(ax, arena)
        draw_robot(ax, arena.start_pose(), body)
        lf = "–" if r.lf is None else f"{r.lf:.2f}"
        ax.set_title(f"{r.arena_seed} ({r.kind[0]}) L/F {lf}", fontsize=6)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_xlabel("")
        ax.set_ylabel("")
        for spine in ax.spines.values():
            spine.set_edgecolor(VERDICT_COLOURS[r.verdict])
            spine.set_linewidth(3)
    for ax in axes[n:]:
        ax.axis("off")
    fig.suptitle("Arenas, framed by learned against fixed: green better, red worse, grey "
                 "level (r rooms, c clutter, m mixed)", fontsize=8)
    return save_png(fig, path, dpi=110)
