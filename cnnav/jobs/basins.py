"""``cnnav basins``: the Fig. 3 basins map written into a fresh run directory."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cnnav.config import ExperimentConfig
from cnnav.errors import ConfigError, located
from cnnav.model.basins import basins_map
from cnnav.modelfile import load_model, resolve_model_path
from cnnav.runs import Run, atomic_write_bytes, atomic_write_json, atomic_write_text


def _csv(bmap) -> str:
    head = "y\\x," + ",".join(f"{v:.6g}" for v in bmap.values)
    rows = [f"{y:.6g}," + ",".join(str(int(c)) for c in row)
            for y, row in zip(bmap.values, bmap.codes, strict=True)]
    return "\n".join([head, *rows]) + "\n"


def run_basins(
    config: ExperimentConfig,
    grid: int = 41,
    model: Path | None = None,
    out: Path | None = None,
    progress=None,
) -> tuple[Path, dict]:
    """Compute the basins map and write map PNG, legend PNG, codes (.npy, .csv), summary.json.

    Returns the run directory and the summary.
    """
    from cnnav.draw.basins import plot_basins, plot_legend

    if grid < 2:
        raise ConfigError(located("--grid", None, f"must be at least 2 (got {grid})"))
    theta = None
    if model is not None:
        m = load_model(model, config)
        theta = np.asarray(m.sensing.theta, dtype=np.float64)
    rng = np.random.default_rng(config.seed)
    extra = {"grid": grid, "model": str(resolve_model_path(model)) if model else None}
    with Run.create(config, "basins", out, **extra) as run:
        bmap = basins_map(grid, rng, config.rdcnn, theta=theta, progress=progress)
        summary = bmap.summary(config.seed)
        summary["model"] = extra["model"]
        buf = _npy_bytes(bmap.codes)
        atomic_write_bytes(run.path / "codes.npy", buf)
        atomic_write_text(run.path / "codes.csv", _csv(bmap))
        plot_basins(bmap, run.path / "basins.png")
        plot_legend(bmap, run.path / "patterns.png")
        atomic_write_json(run.path / "summary.json", summary)
    return run.path, summary


def _npy_bytes(arr: np.ndarray) -> bytes:
    import io

    buf = io.BytesIO()
    np.save(buf, arr)
    return buf.getvalue()
