"""The baselines' figures (matplotlib object API): a training run's curves (targets found and
contact events per window of actions, the return of each training episode), and a compare's
learning curves (every learner's P0-P3 test actions against its training actions)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from cnnav.draw.common import save_png


def plot_baseline_curves(curves: dict, path: Path, title: str) -> Path:
    """``curves``: :meth:`cnnav.rl.baseline.Curves.to_json`."""
    fig = Figure(figsize=(7, 5.2))
    top, bottom = fig.subplots(2, 1, sharex=True)
    w = curves["windows"]
    ends = [x["end"] for x in w]
    top.plot(ends, [x["targets"] for x in w], "o-", color="tab:green", ms=3, label="targets")
    top.plot(ends, [x["collisions"] for x in w], "s-", color="tab:red", ms=3,
             label="contact events")
    top.set_ylabel(f"per {curves['window']} actions")
    top.legend(fontsize=8)
    top.grid(alpha=0.3)
    ep = curves["episodes"]
    bottom.plot([x["end"] for x in ep], [x["return"] for x in ep], "o-", color="tab:blue", ms=4)
    bottom.set_ylabel("episode return")
    bottom.set_xlabel("training actions")
    bottom.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_png(fig, path)


def learning_curves_figure(curves: dict) -> Figure:
    """``curves``: :func:`cnnav.jobs.baseline_report.learning_curves`. A line per learner:
    the mean over seeds of its P0-P3 test actions (95 % CI band) after each share of its
    training budget, the sequences finished written at the last point; the cap dashed."""
    from cnnav.draw.trajectory import POLICY_COLOURS
    from cnnav.evaluation import LABELS

    fig = Figure(figsize=(9.5, 4.8))
    ax = fig.subplots()
    # many learners: fainter CI bands, so the lines stay readable where the bands overlap
    band = 0.12 if len(curves["learners"]) <= 4 else 0.05
    for learner, points in curves["learners"].items():
        x = np.array([p["actions"] for p in points], dtype=float)
        y = np.array([p["mean"] for p in points])
        ci = np.array([p["ci95"] or 0.0 for p in points])
        c = POLICY_COLOURS.get(learner, "tab:blue")
        ax.plot(x, y, "o-", color=c, ms=4, label=LABELS.get(learner, learner))
        ax.fill_between(x, np.clip(y - ci, 0, None), y + ci, color=c, alpha=band)
        last = points[-1]
        ax.annotate(f"{last['finished']}/{last['runs']}", (x[-1], y[-1]), xytext=(4, 0),
                    textcoords="offset points", fontsize=7, color=c, va="center")
    ax.axhline(curves["cap"], ls="--", color="gray", lw=0.8,
               label=f"cap ({curves['cap']} actions: unfinished)")
    ax.set_xscale("log")
    ax.set_xlabel("training actions (log)")
    ax.set_ylabel("P0-P3 test actions (mean over seeds)")
    ax.set_ylim(0, curves["cap"] * 1.08)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.06, 1.0))
    ax.set_title("Learning curves: test actions against training actions (number: sequences "
                 "finished at the end)", fontsize=9)
    fig.tight_layout()
    return fig


def plot_learning_curves(curves: dict, path: Path) -> Path:
    """:func:`learning_curves_figure` as a PNG at ``path``."""
    return save_png(learning_curves_figure(curves), path)
