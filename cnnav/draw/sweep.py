"""The sweep figure: the sort metric (mean and 95 % CI over seeds) against each swept
parameter, one panel per parameter, the cells sharing the other parameters' values joined."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from cnnav.draw.common import distinct_colours, save_png


def plot_sweep(plan, rows, path: Path) -> Path:
    """``plan``: :class:`~cnnav.jobs.sweep.SweepPlan`; ``rows``: its
    :class:`~cnnav.jobs.sweep.SweepRow` list."""
    from cnnav.jobs.sweep import METRICS

    metric = METRICS[plan.metric]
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
