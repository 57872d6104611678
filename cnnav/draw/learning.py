"""Learning-curve figures: Fig. 4 (new patterns), Fig. 7 (k of the most used patterns),
reward, and targets / collisions per 1,000 actions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from cnnav.draw.common import draw_pattern, save_png
from cnnav.recording.curves import Curves

WEIGHT_NAMES = ("k_o (optomotor)", "k_a (avoidance)", "k_p (phonotaxis)")
WEIGHT_COLOURS = ("tab:blue", "tab:red", "tab:green")


def plot_new_patterns(c: Curves, path: Path) -> Path:
    w = c.windows(100)
    fig = Figure(figsize=(7, 3.2))
    ax = fig.subplots()
    ax.bar(w["start"] + 50, w["new_patterns"], width=90, color="tab:purple")
    ax.set_xlabel("action")
    ax.set_ylabel("new patterns per 100 actions")
    ax.set_title(f"Fig. 4: new patterns during learning ({len(np.unique(c.code))} in all)")
    ax.grid(alpha=0.3)
    return save_png(fig, path)


def plot_weights(c: Curves, path: Path, n: int = 4) -> Path:
    codes = c.most_used(n)
    fig = Figure(figsize=(8, 2.0 * max(1, len(codes))))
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
    axes[0, 0].legend(fontsize=7, ncol=3, loc="upper left", bbox_to_anchor=(0, 1.35))
    axes[-1, 0].set_xlabel("action")
    fig.suptitle("Fig. 7: weights of the most used patterns", y=1.02)
    return save_png(fig, path)


def plot_reward(c: Curves, path: Path) -> Path:
    w = c.windows(100)
    fig = Figure(figsize=(7, 3.2))
    ax = fig.subplots()
    ax.plot(w["start"] + 50, w["mean_rf"], color="tab:orange")
    ax.set_xlabel("action")
    ax.set_ylabel("mean RF per 100 actions")
    ax.set_title("Reward during learning")
    ax.grid(alpha=0.3)
    return save_png(fig, path)


def plot_targets_collisions(c: Curves, path: Path) -> Path:
    w = c.windows(1000)
    fig = Figure(figsize=(7, 3.2))
    ax = fig.subplots()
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
    return save_png(fig, path)


def plot_learning(c: Curves, out: Path) -> list[Path]:
    """All learning figures into ``out``."""
    if len(c.step) == 0:
        return []
    return [
        plot_new_patterns(c, out / "new_patterns.png"),
        plot_weights(c, out / "weights.png"),
        plot_reward(c, out / "reward.png"),
        plot_targets_collisions(c, out / "targets_collisions.png"),
    ]
