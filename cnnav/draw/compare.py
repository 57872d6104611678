"""Comparison figures: per sequence and policy, mean and 95 % CI over seeds; the spread of
the heading tables (Tables 4 and 5)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from cnnav.draw.common import save_png
from cnnav.draw.trajectory import POLICY_COLOURS
from cnnav.evaluation import COMPARED_ORDER, HEADING_ORDER, POLICY_ORDER

#: the metrics of Tables 2-3 drawn on a symmetric log axis (linear below ``linthresh``): the
#: random policy's outliers (hundreds to thousands of contact events) would squash the others
SYMLOG = {"collisions": 10.0}


def metric_figure(rows: dict, metric: str, n_seeds: int, cap: int | None = None) -> Figure:
    """``rows``: Table 2 or 3 (:class:`~cnnav.jobs.report.SequenceRow` by sequence). Grouped
    bars (mean, 95 % CI over seeds, dots = single seeds) and the paper's values (diamonds).
    Runs stopped at the action limit ``cap`` (the cells' ``unfinished``) are counted above
    their bar and, for actions, drawn as triangles at the dashed limit line (a bar with such
    runs is a lower bound: hatched). A CI reaching below 0 is cut at 0 and marked there."""
    seqs = list(rows)
    fig = Figure(figsize=(1.9 * len(seqs) + 2.6, 4.2))
    ax = fig.subplots()
    pols = [p for p in COMPARED_ORDER if p in POLICY_ORDER
            or any(p in rows[s].ours for s in seqs)]
    width = 0.78 / len(pols)
    any_capped = any_cut = False
    top = 0.0  # the highest thing drawn
    for j, pol in enumerate(pols):
        x = np.arange(len(seqs)) + (j - (len(pols) - 1) / 2) * width
        cells = [rows[s].ours.get(pol) for s in seqs]
        means = np.array([c.mean if c else np.nan for c in cells])
        cis = np.array([c.ci95 if c and c.ci95 is not None else 0.0 for c in cells])
        cut = np.isfinite(means) & (means - cis < 0)
        lower = np.where(cut, np.nan_to_num(means), cis)
        capped = [bool(c and c.unfinished) for c in cells]
        ax.bar(x, means, width * 0.92, yerr=[lower, cis], capsize=3, color=POLICY_COLOURS[pol],
               alpha=0.85, label=pol, hatch=["//" if k else "" for k in capped],
               edgecolor="white", error_kw={"lw": 1})
        if cut.any():
            any_cut = True
            ax.plot(x[cut], np.zeros(cut.sum()), "v", color="black", ms=6, zorder=6,
                    clip_on=False)
        for xi, c in zip(x, cells, strict=True):
            if not c:
                continue
            vals = np.asarray(c.values, dtype=float)
            at_cap = vals >= cap if cap is not None and metric == "actions" else np.zeros(
                len(vals), bool)
            ax.plot(np.full((~at_cap).sum(), xi), vals[~at_cap], ".", color="black", ms=3,
                    zorder=5)
            if at_cap.any():  # side by side, not on top of each other
                k = int(at_cap.sum())
                ax.plot(xi + width * 0.3 * np.linspace(-1, 1, k) * (k > 1), vals[at_cap], "^",
                        color="red", mec="black", ms=6, zorder=6)
            high = max(float(np.nanmax(vals)), c.mean + (c.ci95 or 0))
            top = max(top, high)
            if c.unfinished:
                any_capped = True
                ax.annotate(f"{c.unfinished}/{c.n}\ncapped", (xi, high), xytext=(0, 4),
                            textcoords="offset points", ha="center", va="bottom", fontsize=6,
                            color="red")
        paper = [rows[s].paper[pol] if rows[s].paper and pol in rows[s].paper else np.nan
                 for s in seqs]
        ax.plot(x, paper, "D", color="white", mec="black", ms=6,
                label="paper" if j == 0 else None, zorder=7)
    if metric in SYMLOG:  # room above for the counts of capped runs
        ax.set_yscale("symlog", linthresh=SYMLOG[metric], linscale=0.6)
        ax.set_ylim(0, max(top, SYMLOG[metric]) * 4)
    else:
        ax.set_ylim(0, max(top, 1) * 1.15)
    handles, _ = ax.get_legend_handles_labels()
    if cap is not None and metric == "actions" and any_capped:
        ax.axhline(cap, color="red", ls="--", lw=0.8, zorder=1)
        handles.append(Line2D([], [], color="red", ls="--", marker="^", mec="black",
                              label=f"run stopped at the action limit ({cap:,})"))
    if any_capped:
        handles.append(Patch(fc="lightgrey", hatch="//", ec="white",
                             label="with capped runs: a lower bound"))
    if any_cut:
        handles.append(Line2D([], [], ls="", marker="v", color="black",
                              label="95 % CI reaches below 0 (cut)"))
    ax.set_xticks(np.arange(len(seqs)), seqs)
    scale = f" (log scale above {SYMLOG[metric]:g})" if metric in SYMLOG else ""
    ax.set_ylabel(f"{metric}{scale}")
    ax.set_title(f"{metric.capitalize()} per sequence: mean and 95 % CI over {n_seeds} "
                 f"seed{'s' if n_seeds != 1 else ''} (dots: seeds; diamonds: paper)", fontsize=9)
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
              frameon=False)
    ax.grid(alpha=0.3, axis="y")
    return fig


def plot_metric(rows: dict, metric: str, path: Path, n_seeds: int,
                cap: int | None = None) -> Path:
    """:func:`metric_figure` as a PNG at ``path``."""
    return save_png(metric_figure(rows, metric, n_seeds, cap), path)


#: the heading tables' panels: the episode's metric, its label, the paper's key of the metric
#: (:data:`~cnnav.evaluation.PAPER_TABLE4`; None: the paper has no such row)
HEADING_PANELS = (("actions", "steps", "steps"),
                  ("collisions", "collisions (contact events)", "collisions"),
                  ("contact_actions", "actions in contact", None))


def headings_figure(episodes: list, name: str, title: str,
                    paper: dict[str, dict[str, tuple[float, float]]] | None = None) -> Figure:
    """``episodes``: :class:`~cnnav.jobs.test.EpisodeResult` (those whose sequence is
    ``name``, e.g. table4, are drawn): a box per policy of each metric, ``title`` above;
    ``paper``: the paper's (mean, std) per metric and policy, drawn beside ours (diamond and
    whisker) and written under each policy's name."""
    fig = Figure(figsize=(11, 3.8))
    axes = fig.subplots(1, len(HEADING_PANELS))
    fig.suptitle(f"{title}: all headings and seeds"
                 + ("; black diamonds: the paper's mean ± std" if paper else ""), fontsize=9)
    for ax, (metric, label, key) in zip(axes, HEADING_PANELS, strict=True):
        data, labels = [], []
        for pol in HEADING_ORDER:
            vals = [getattr(e, metric) for e in episodes if e.spec.sequence_name == name
                    and e.spec.policy == pol]
            if vals:
                data.append(vals)
                labels.append(pol)
        ours = (paper or {}).get(key) if key else None
        ticks = []
        for i, (pol, vals) in enumerate(zip(labels, data, strict=True), start=1):
            m, sd = np.mean(vals), np.std(vals, ddof=1) if len(vals) > 1 else 0.0
            tick = f"{pol}\nours {m:.1f} ± {sd:.1f}"
            if ours and pol in ours:
                pm, psd = ours[pol]
                ax.errorbar([i + 0.32], [pm], yerr=[psd], fmt="D", color="black", ms=6,
                            capsize=3, zorder=6, label="paper" if not ticks else None)
                tick += f"\npaper {pm:g} ± {psd:g}"
            ticks.append(tick)
        if data:
            ax.boxplot(data, tick_labels=ticks)
            for i, vals in enumerate(data, start=1):
                ax.plot(np.random.default_rng(i).normal(i, 0.04, len(vals)), vals, ".",
                        color=POLICY_COLOURS[labels[i - 1]], ms=4)
            ax.tick_params(axis="x", labelsize=7)
        ax.set_title(label, fontsize=8)
        ax.grid(alpha=0.3, axis="y")
    return fig


def plot_headings(episodes: list, name: str, title: str, path: Path,
                  paper: dict[str, dict[str, tuple[float, float]]] | None = None) -> Path:
    """:func:`headings_figure` as a PNG at ``path``."""
    return save_png(headings_figure(episodes, name, title, paper), path)
