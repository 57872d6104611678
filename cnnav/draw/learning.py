"""Learning-curve figures: Fig. 4 (new patterns), Fig. 7 (k of the most used patterns),
reward, targets / collisions per 1,000 actions, and the learning diagnostics."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from cnnav.draw.common import FigureTask, draw_pattern, draw_shared, save_png
from cnnav.recording.curves import Curves
from cnnav.recording.diagnostics import LearningDiagnostics

#: the learning figures, in the order they are listed
LEARN_FIGURES = ("new_patterns.png", "weights.png", "reward.png", "targets_collisions.png",
                 "diagnostics.png")
WEIGHT_NAMES = ("k_o (optomotor)", "k_a (avoidance)", "k_p (phonotaxis)")
WEIGHT_COLOURS = ("tab:blue", "tab:red", "tab:green")


def _single_axes() -> tuple[Figure, object]:
    """A 7 x 3.2 in figure with one axes and fixed margins for a title and axis labels."""
    fig = Figure(figsize=(7, 3.2))
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.16, top=0.9)
    return fig, fig.subplots()


def _save(fig: Figure, path: Path) -> Path:
    """The learning figures are laid out by hand (fixed margins): saved at their size, without
    the second drawing pass with which ``bbox_inches="tight"`` crops (0.8 -> 0.5 s for the
    five of a run, which a compare draws for every seed)."""
    return save_png(fig, path, bbox_inches=None)


def plot_new_patterns(c: Curves, path: Path) -> Path:
    w = c.windows(100)
    fig, ax = _single_axes()
    ax.bar(w["start"] + 50, w["new_patterns"], width=90, color="tab:purple")
    ax.set_xlabel("action")
    ax.set_ylabel("new patterns per 100 actions")
    ax.set_title(f"Fig. 4: new patterns during learning ({len(np.unique(c.code))} in all)")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_weights(c: Curves, path: Path, n: int = 4) -> Path:
    codes = c.most_used(n)
    rows = max(1, len(codes))
    height = 2.0 * rows + 0.9  # 0.9 in above the rows for the title and the legend
    fig = Figure(figsize=(8, height))
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.45 / height, top=1 - 0.9 / height,
                        hspace=0.25, wspace=0.08)
    axes = fig.subplots(len(codes), 2, gridspec_kw={"width_ratios": [6, 1]}, squeeze=False)
    for row, code in enumerate(codes):
        ax = axes[row, 0]
        sel = c.code == code
        for i in range(3):
            ax.plot(c.step[sel], c.k[sel, i], color=WEIGHT_COLOURS[i], lw=1,
                    label=WEIGHT_NAMES[i] if row == 0 else None)
        ax.set_ylim(-0.05, 1.05)
        ax.set_ylabel(f"k of {code}\n({sel.sum()} uses)", fontsize=8)
        ax.grid(alpha=0.3)
        draw_pattern(axes[row, 1], code)
    fig.legend(fontsize=7, ncol=3, loc="upper left", bbox_to_anchor=(0.1, 1 - 0.45 / height))
    axes[-1, 0].set_xlabel("action")
    fig.suptitle("Fig. 7: weights of the most used patterns", y=1 - 0.08 / height)
    return _save(fig, path)


def plot_reward(c: Curves, path: Path) -> Path:
    w = c.windows(100)
    fig, ax = _single_axes()
    ax.plot(w["start"] + 50, w["mean_rf"], color="tab:orange")
    ax.set_xlabel("action")
    ax.set_ylabel("mean RF per 100 actions")
    ax.set_title("Reward during learning")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_targets_collisions(c: Curves, path: Path) -> Path:
    w = c.windows(1000)
    fig, ax = _single_axes()
    x = w["start"] / 1000
    ax.bar(x - 0.27, w["targets"], width=0.27, label="targets found", color="tab:green")
    ax.bar(x, w["collisions"], width=0.27, label="collisions (contact events)", color="tab:red")
    ax.bar(x + 0.27, w["contact_actions"], width=0.27, label="actions in contact",
           color="tab:orange")
    ax.set_xlabel("thousand actions")
    ax.set_ylabel("per 1,000 actions")
    ax.set_title("Targets and collisions during learning")
    ax.legend()
    ax.grid(alpha=0.3, axis="y")
    return _save(fig, path)


def plot_learning(c: Curves, out: Path, diagnostics: LearningDiagnostics | None = None,
                  processes: int = 1) -> list[Path]:
    """All learning figures into ``out`` (``diagnostics.png`` with ``diagnostics``), drawn
    by ``processes`` processes (:func:`cnnav.draw.common.draw_shared`)."""
    if len(c.step) == 0:
        return []
    # in an order that shares them evenly between two processes (the first takes the 1st,
    # 3rd and 5th): weights (~0.23 s), targets and collisions (0.09) and reward (0.07)
    # against diagnostics (0.25) and new patterns (0.13)
    tasks: list[FigureTask] = [
        (out / "weights.png", lambda: plot_weights(c, out / "weights.png")),
        (out / "new_patterns.png", lambda: plot_new_patterns(c, out / "new_patterns.png")),
        (out / "targets_collisions.png",
         lambda: plot_targets_collisions(c, out / "targets_collisions.png")),
        (out / "reward.png", lambda: plot_reward(c, out / "reward.png")),
    ]
    if diagnostics:
        tasks.insert(1, (out / "diagnostics.png",
                         lambda: plot_diagnostics(diagnostics, out / "diagnostics.png")))
    return sorted(draw_shared(tasks, processes), key=lambda p: LEARN_FIGURES.index(p.name))


def plot_diagnostics(d: LearningDiagnostics, path: Path) -> Path:
    """Learning diagnostics: per block targets, in-contact rate and mean sigma; histograms
    of the k sums (over uses) and of the pattern use counts."""
    fig = Figure(figsize=(11, 6.4))
    grid = fig.add_gridspec(2, 6, left=0.07, right=0.98, bottom=0.15, top=0.9, wspace=1.4,
                            hspace=0.5)
    x = np.array([b.start for b in d.blocks], dtype=float) / 1000
    per_block = (
        ([b.targets for b in d.blocks], "targets found", "tab:green"),
        ([100 * b.in_contact_rate for b in d.blocks], "actions in contact [%]", "tab:red"),
        ([b.mean_sigma for b in d.blocks], "mean sigma of patterns used", "tab:purple"),
    )
    for i, (y, label, colour) in enumerate(per_block):
        ax = fig.add_subplot(grid[0, 2 * i : 2 * i + 2])
        ax.bar(x + 0.5 * d.block / 1000, y, width=0.8 * d.block / 1000, color=colour)
        ax.set_xlabel("thousand actions")
        ax.set_ylabel(f"{label}\nper {d.block:,} actions", fontsize=8)
        ax.grid(alpha=0.3, axis="y")
    ax = fig.add_subplot(grid[1, :3])
    e = np.array(d.k_sum.edges)
    ax.bar(e[:-1], d.k_sum.counts, width=np.diff(e), align="edge", color="tab:blue")
    med = d.k_sum.median
    ax.set_xlabel("k_o + k_a + k_p of the final patterns")
    ax.set_ylabel("uses")
    ax.set_title(f"k sums over {d.k_sum.n} uses"
                 + (f" (median {med:.2f}; fixed policy: 0.6)" if med is not None else ""),
                 fontsize=9)
    ax.grid(alpha=0.3, axis="y")
    ax = fig.add_subplot(grid[1, 3:])
    e = d.use_counts.edges
    labels = [f"{int(a)}-{int(b) - 1}" if b - a > 1 else f"{int(a)}"
              for a, b in zip(e[:-1], e[1:], strict=True)]
    labels[-1] = f">={int(e[-2])}"
    ax.bar(range(len(labels)), d.use_counts.counts, color="tab:orange")
    ax.set_xticks(range(len(labels)), labels, rotation=45, fontsize=7)
    ax.set_xlabel("uses of a pattern")
    ax.set_ylabel("patterns")
    ax.set_title(f"{d.patterns} patterns, {d.patterns_rare} used < {d.rare} times", fontsize=9)
    ax.grid(alpha=0.3, axis="y")
    fig.suptitle(f"Learning diagnostics: {d.actions} actions, {d.targets} targets")
    return _save(fig, path)
