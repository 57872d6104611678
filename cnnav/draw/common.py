"""Shared figure helpers: distinct colours, pattern tiles, atomic PNG saving."""

from __future__ import annotations

import io
import os
import signal
import traceback
from collections.abc import Callable, Sequence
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
    atomically; returns the path. zlib level 1 instead of Pillow's 6: measured on a learning
    run's five figures, 20 % less time for 17 % more bytes (0.59 -> 0.47 s, 396 -> 465 KiB)."""
    buf = io.BytesIO()
    FigureCanvasAgg(fig).print_figure(buf, format="png", dpi=dpi, bbox_inches=bbox_inches,
                                      pil_kwargs={"compress_level": 1})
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


#: a figure to draw: the file it writes, and the call that draws and writes it
FigureTask = tuple[Path, Callable[[], object]]


def draw_shared(tasks: Sequence[FigureTask], processes: int = 1) -> list[Path]:
    """Draw ``tasks``, sharing them between this process and ``processes - 1`` forked ones
    (each takes every ``processes``-th task, in order; matplotlib draws in one thread, and a
    run's figures are independent). Returns the files in the order of ``tasks``. A forked
    process's error is raised here (RuntimeError with its traceback); on any error here the
    forked processes are stopped first. Without fork, or with one process: one after another.
    """
    tasks = list(tasks)
    processes = min(processes, len(tasks))
    if processes <= 1 or not hasattr(os, "fork"):
        for _, draw in tasks:
            draw()
        return [path for path, _ in tasks]
    children = [_fork_drawing(tasks[k::processes]) for k in range(1, processes)]
    try:
        for _, draw in tasks[0::processes]:
            draw()
    except BaseException:
        for pid, fd in children:
            _end_child(pid, fd, kill=True)
        raise
    errors = [e for pid, fd in children if (e := _end_child(pid, fd))]
    if errors:
        raise RuntimeError("drawing in a forked process failed:\n" + "\n".join(errors))
    return [path for path, _ in tasks]


def _fork_drawing(tasks: Sequence[FigureTask]) -> tuple[int, int]:
    """A forked process drawing ``tasks``; (its pid, the read end of the pipe on which it
    reports an error). It leaves by ``os._exit``: none of this process's cleanup (files,
    a robot link) runs twice."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child
        code = 0
        try:
            os.close(read)
            for _, draw in tasks:
                draw()
        except BaseException:
            code = 1
            try:
                os.write(write, traceback.format_exc().encode()[-8000:])
            except BaseException:
                pass
        finally:
            os._exit(code)
    os.close(write)
    return pid, read


def _end_child(pid: int, fd: int, kill: bool = False) -> str:
    """Wait for a drawing process (SIGKILL it first with ``kill``); its error text, or ""."""
    if kill:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    with os.fdopen(fd, "rb") as fh:
        text = fh.read().decode(errors="replace").strip()
    code = os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
    if kill or code == 0:
        return ""
    return text or f"exit status {code}"
