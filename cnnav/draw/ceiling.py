"""The ceiling search's figure: the best and the median candidate of each CMA-ES generation,
against the fixed weights' score, and the table found, a bar group per context."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from cnnav.draw.common import save_png
from cnnav.model.ceiling import context_names


def plot_search(result, path: Path) -> Path:
    """``result``: a :class:`~cnnav.jobs.ceiling.CeilingResult`."""
    fig = Figure(figsize=(11, 3.8))
    ax, bx = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.4]})
    g = np.array([h.index for h in result.history])
    ax.plot(g, [h.best for h in result.history], "o-", ms=3, label="best candidate")
    ax.plot(g, [h.median for h in result.history], "s-", ms=3, label="median candidate")
    if np.isfinite(result.fixed_score):
        ax.axhline(result.fixed_score, color="k", ls="--", lw=1,
                   label=f"fixed, selection seeds ({result.fixed_score:.0f})")
    ax.axhline(result.select_score, color="C2", ls=":", lw=1.5,
               label=f"table, selection seeds ({result.select_score:.0f})")
    ax.set_xlabel("CMA-ES generation")
    ax.set_ylabel("mean actions per episode (search seeds)")
    ax.set_title("Ceiling search", fontsize=10)
    ax.legend(fontsize=7)
    t = result.table
    names = context_names(t.front_m, t.phase_deg)
    k = np.array(t.k)
    x = np.arange(len(names))
    for i, (label, colour) in enumerate(zip(("k_o", "k_a", "k_p"), ("C0", "C1", "C3"),
                                            strict=True)):
        bx.bar(x + (i - 1) * 0.27, k[:, i], 0.27, label=label, color=colour)
    bx.set_xticks(x, names, rotation=60, ha="right", fontsize=6)
    bx.set_ylim(0, 1.05)
    bx.set_ylabel("weight")
    bx.set_title("The table: weights per context", fontsize=10)
    bx.legend(fontsize=7)
    return save_png(fig, path)
