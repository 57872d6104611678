"""The baseline's learning curves: targets found and contact events per window of actions,
and the return of each training episode (matplotlib object API)."""

from __future__ import annotations

from pathlib import Path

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
