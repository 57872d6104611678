"""Comparison figures: per sequence and policy, mean and 95 % CI over seeds; the spread of
the heading tables (Tables 4 and 5)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from cnnav.draw.common import save_png
from cnnav.draw.trajectory import POLICY_COLOURS
from cnnav.evaluation import BASELINE_ORDER, COMPARED_ORDER, POLICY_ORDER


def plot_metric(rows: dict, metric: str, path: Path, n_seeds: int) -> Path:
    """``rows``: Table 2 or 3 (:class:`~cnnav.jobs.report.SequenceRow` by sequence). Grouped bars (mean, 95 % CI over seeds, dots = single seeds) and the paper's values."""
    seqs = list(rows)
    fig = Figure(figsize=(1.9 * len(seqs) + 2, 3.8))
    ax = fig.subplots()
    pols = [p for p in COMPARED_ORDER if p in POLICY_ORDER
            or any(p in rows[s].ours for s in seqs)]
    width = 0.78 / len(pols)
    for j, pol in enumerate(pols):
        x = np.arange(len(seqs)) + (j - (len(pols) - 1) / 2) * width
        cells = [rows[s].ours.get(pol) for s in seqs]
        means = [c.mean if c else np.nan for c in cells]
        cis = [c.ci95 if c and c.ci95 is not None else 0 for c in cells]
        lower = [min(ci, m) if np.isfinite(m) else 0 for ci, m in zip(cis, means, strict=True)]
        ax.bar(x, means, width * 0.92, yerr=[lower, cis], capsize=3, color=POLICY_COLOURS[pol],
               alpha=0.85, label=pol)
        for xi, c in zip(x, cells, strict=True):
            if c:
                ax.plot(np.full(len(c.values), xi), c.values, ".", color="black", ms=3)
        paper = [rows[s].paper[pol] if rows[s].paper and pol in rows[s].paper else np.nan
                 for s in seqs]
        ax.plot(x, paper, "D", color="white", mec="black", ms=6,
                label="paper" if j == 0 else None, zorder=5)
    ax.set_xticks(np.arange(len(seqs)), seqs)
    ax.set_ylabel(metric)
    ax.set_title(f"{metric.capitalize()} per sequence: mean and 95 % CI over {n_seeds} seeds "
                 "(dots: seeds; diamonds: paper)", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    return save_png(fig, path)


#: the heading tables' panels: the episode's metric, its label
HEADING_PANELS = (("actions", "steps"), ("collisions", "collisions (contact events)"),
                  ("contact_actions", "actions in contact"))


def plot_headings(episodes: list, name: str, title: str, path: Path) -> Path:
    """``episodes``: :class:`~cnnav.jobs.test.EpisodeResult` (those whose sequence is
    ``name``, e.g. table4, are drawn): a box per policy of each metric, ``title`` above."""
    fig = Figure(figsize=(11, 3.4))
    axes = fig.subplots(1, len(HEADING_PANELS))
    fig.suptitle(f"{title}: all headings and seeds", fontsize=9)
    for ax, (metric, label) in zip(axes, HEADING_PANELS, strict=True):
        data, labels = [], []
        for pol in ("fixed", "learned", *BASELINE_ORDER):
            vals = [getattr(e, metric) for e in episodes if e.spec.sequence_name == name
                    and e.spec.policy == pol]
            if vals:
                data.append(vals)
                labels.append(pol)
        if data:
            ax.boxplot(data, tick_labels=labels)
            for i, vals in enumerate(data, start=1):
                ax.plot(np.random.default_rng(i).normal(i, 0.04, len(vals)), vals, ".",
                        color=POLICY_COLOURS[labels[i - 1]], ms=4)
        ax.set_title(label, fontsize=8)
        ax.grid(alpha=0.3, axis="y")
    return save_png(fig, path)
