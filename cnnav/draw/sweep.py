"""The sweep figure: the sort metric (mean and 95 % CI over seeds) against each swept
parameter, one panel per parameter, the cells sharing the other parameters' values joined."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from cnnav.draw.common import distinct_colours, save_png


def plot_sweep(plan, rows, path: Path, metric) -> Path:
    """``plan``: :class:`~cnnav.jobs.sweep.SweepPlan`; ``rows``: its
    :class:`~cnnav.jobs.sweep.SweepRow` list; ``metric``: the plan's
    :class:`~cnnav.jobs.sweep.Metric` (its title, which way is better)."""
    keys = [k for k, _ in plan.grid]
    fig = Figure(figsize=(4.2 * len(keys) + 0.5, 3.6))
    axes = np.atleast_1d(fig.subplots(1, len(keys), squeeze=False)[0])
    by_id = {r.cell.id: r for r in rows}
    for ax, (key, values) in zip(axes, plan.grid, strict=True):
        numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
        xs = {json.dumps(v): (float(v) if numeric else i) for i, v in enumerate(values)}
        others = [k for k in keys if k != key]
        groups: dict[str, list] = {}
        for c in plan.cells:
            vals = dict(c.values)
            label = ", ".join(f"{k.split('.')[-1]}={json.dumps(vals[k])}" for k in others)
            groups.setdefault(label, []).append((xs[json.dumps(vals[key])], by_id[c.id]))
        colours = distinct_colours(len(groups))
        for (label, items), colour in zip(groups.items(), colours, strict=True):
            items.sort(key=lambda t: t[0])
            x = np.array([t[0] for t in items])
            s = [t[1].metrics[plan.metric] for t in items]
            ax.errorbar(x, [v.mean for v in s], yerr=[v.ci95 if v.n > 1 else 0 for v in s],
                        fmt="o-", color=colour, capsize=3, label=label or None)
            for xi, r in zip(x, (t[1] for t in items), strict=True):
                if r.baseline:
                    ax.plot(xi, r.metrics[plan.metric].mean, "s", mfc="none", mec="black",
                            ms=11, label="baseline")
        if not numeric:
            ax.set_xticks(list(xs.values()), list(xs))
        ax.set_xlabel(key)
        ax.set_ylabel(plan.metric)
        ax.grid(alpha=0.3)
        if others or len(groups) > 1:
            ax.legend(fontsize=7)
    better = "lower" if metric.lower_is_better else "higher"
    fig.suptitle(f"{metric.title} ({better} is better): mean and 95 % CI over "
                 f"{len(plan.seeds)} seeds", fontsize=9)
    return save_png(fig, path)


#: the policies' panels of a one-key sweep: (title, {label: metric}), the learned policy's
#: metric drawn against the swept value, the others as bands (mean ± CI over the cells)
POLICY_PANELS = (
    ("Table 2: actions, sum over P0-P3", {"learned": "table2_learned_actions",
                                          "fixed": "table2_fixed_actions",
                                          "ceiling": "table2_ceiling_actions"}),
    ("Table 4: steps, mean over headings", {"learned": "table4_learned_steps",
                                            "fixed": "table4_fixed_steps",
                                            "ceiling": "table4_ceiling_steps"}),
)


def plot_policies(plan, rows, path: Path) -> Path:
    """A one-key sweep (e.g. the learning budget): per Table 2 and 4, the learned policy's
    mean and 95 % CI over seeds against the swept value (log axis when it spans a decade),
    the fixed weights and the ceiling (which the swept key may leave alone) as points beside
    it in their colours."""
    from cnnav.draw.trajectory import POLICY_COLOURS

    (key, values), = plan.grid
    by_id = {r.cell.id: r for r in rows}
    cells = [(float(v), by_id[c.id]) for v, c in zip(values, plan.cells, strict=True)]
    cells.sort(key=lambda t: t[0])
    x = np.array([v for v, _ in cells])
    fig = Figure(figsize=(10, 3.8))
    axes = fig.subplots(1, len(POLICY_PANELS))
    for ax, (title, metrics) in zip(axes, POLICY_PANELS, strict=True):
        for j, (label, metric) in enumerate(metrics.items()):
            s = [r.metrics[metric] for _, r in cells]
            if not any(v.n for v in s):
                continue
            ax.errorbar(x * (1 + 0.04 * (j - 1)), [v.mean for v in s],
                        yerr=[v.ci95 if v.n > 1 else 0 for v in s], fmt="o-" if j == 0 else "s:",
                        color=POLICY_COLOURS[label], capsize=3, label=label)
        if x.min() > 0 and x.max() / x.min() >= 10:
            ax.set_xscale("log")
        ax.set_xticks(x, [f"{v:g}" for v in x])
        ax.set_xlabel(key)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"mean and 95 % CI over {len(plan.seeds)} seeds", fontsize=9)
    return save_png(fig, path)
