"""Fig. 3: the basins map and the legend of its patterns."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from cnnav.draw.common import distinct_colours, draw_pattern, save_png
from cnnav.model.basins import BasinsMap


def _colour_index(bmap: BasinsMap, codes: list[int] | None = None):
    """The map's patterns, their colour index per cell and the colours; ``codes``: the
    colour order to use (e.g. shared by two maps; default the map's own, largest first)."""
    pats = bmap.patterns()
    codes = codes or [code for code, _ in pats]
    order = {code: i for i, code in enumerate(codes)}
    idx = np.vectorize(order.__getitem__)(bmap.codes)
    return codes, idx, distinct_colours(len(codes))


def _draw_map(ax, bmap: BasinsMap, title: str | None = None,
              codes: list[int] | None = None) -> None:
    """One basins map on ``ax``: one colour per pattern, C(1,4) on x, C(4,1) on y."""
    pats = bmap.patterns()
    codes, idx, colours = _colour_index(bmap, codes)
    ax.imshow(idx, origin="lower", extent=(-1, 1, -1, 1), cmap=ListedColormap(colours),
              vmin=-0.5, vmax=len(codes) - 0.5, interpolation="nearest", aspect="equal")
    n = bmap.codes.shape[0]
    if bmap.learned:
        ax.set_xlabel("L stimulus -> SN_L -> initial condition of C(1,4)")
        ax.set_ylabel("R stimulus -> SN_R -> initial condition of C(4,1)")
        kind = "learned sensing neurons"
    else:
        ax.set_xlabel("initial condition of C(1,4) (top-right corner)")
        ax.set_ylabel("initial condition of C(4,1) (bottom-left corner)")
        kind = "initial"
    ax.set_title(title or f"Basins of attraction ({kind}): {len(pats)} patterns, {n}x{n} grid")


def plot_basins(bmap: BasinsMap, path: Path) -> Path:
    """The basins map: one colour per pattern, C(1,4) on x, C(4,1) on y, count in the title."""
    fig = Figure(figsize=(6, 5.4))
    _draw_map(fig.subplots(), bmap)
    return save_png(fig, path)


def plot_fig3(before: BasinsMap, after: BasinsMap, path: Path,
              paper: tuple[int, int] = (39, 15)) -> Path:
    """Fig. 3 (a) and (b) side by side: before learning and with the learned SNs (a pattern
    has the same colour in both)."""
    area: dict[int, int] = {}
    for bmap in (before, after):
        for code, cells in bmap.patterns():
            area[code] = area.get(code, 0) + cells
    codes = sorted(area, key=lambda c: (-area[c], c))
    fig = Figure(figsize=(12, 5.6))
    ax_a, ax_b = fig.subplots(1, 2)
    _draw_map(ax_a, before, f"(a) before learning: {len(before.patterns())} patterns "
              f"(paper {paper[0]})", codes)
    _draw_map(ax_b, after, f"(b) learned SN_L, SN_R: {len(after.patterns())} patterns "
              f"(paper {paper[1]})", codes)
    n = before.codes.shape[0]
    fig.suptitle(f"Fig. 3: basins of attraction, {n}x{n} grid, two-input learning")
    return save_png(fig, path)


def plot_legend(bmap: BasinsMap, path: Path) -> Path:
    """The patterns as 4x4 tiles (black = +1) framed in their basin colour, with codes."""
    pats = bmap.patterns()
    _, _, colours = _colour_index(bmap)
    cols = min(10, len(pats))
    rows = math.ceil(len(pats) / cols)
    fig = Figure(figsize=(1.0 * cols, 1.4 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    total = bmap.codes.size
    for k, ax in enumerate(axes.flat):
        if k >= len(pats):
            ax.axis("off")
            continue
        code, count = pats[k]
        draw_pattern(ax, code, edge=colours[k], title=f"{code}\n{100 * count / total:.1f}%")
    fig.suptitle(f"{len(pats)} patterns (code, area); black = +1", fontsize=9)
    return save_png(fig, path)
