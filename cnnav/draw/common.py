"""Shared figure helpers: distinct colours, pattern tiles, atomic PNG saving."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from cnnav.model.rdcnn import code_to_pattern
from cnnav.runs import atomic_write_bytes


def distinct_colours(n: int) -> np.ndarray:
    """``n`` visually distinct RGBA colours (tab20, tab20b, tab20c, then a hue sweep)."""
    base = np.vstack([matplotlib.colormaps[m](np.arange(20)) for m in ("tab20", "tab20b", "tab20c")])
    if n <= len(base):
        return base[:n]
    extra = matplotlib.colormaps["hsv"](np.linspace(0, 1, n - len(base), endpoint=False))
    return np.vstack([base, extra])


def save_png(
    fig: Figure, path: str | Path, dpi: float = 150, bbox_inches: str | None = "tight"
) -> Path:
    """Render ``fig`` to PNG bytes through the Agg canvas (``dpi``; ``bbox_inches="tight"``
    crops to the drawn content, ``None`` keeps the figure size) and write them to ``path``
    atomically; returns the path."""
    buf = io.BytesIO()
    FigureCanvasAgg(fig).print_figure(buf, format="png", dpi=dpi, bbox_inches=bbox_inches)
    return atomic_write_bytes(Path(path), buf.getvalue())


def draw_pattern(ax, code: int, edge=None, title: str | None = None) -> None:
    """Draw a pattern as a 4x4 tile (black = +1, white = -1), optional coloured frame."""
    ax.imshow(code_to_pattern(code) > 0, cmap=ListedColormap(["white", "black"]),
              vmin=0, vmax=1, interpolation="nearest")
    ax.set_xticks([])
    ax.set_yticks([])
    for spine in ax.spines.values():
        spine.set_edgecolor(edge if edge is not None else "grey")
        spine.set_linewidth(3 if edge is not None else 1)
    if title:
        ax.set_title(title, fontsize=7)
