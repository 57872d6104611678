"""``cnnav basins``: the Fig. 3 basins map written into a fresh run directory; with
``--fig3b`` the paper's experiment behind Fig. 3(b): a two-input learning run
(``sensing.inputs: two_obstacle``), then the map before and after it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cnnav.config import ExperimentConfig
from cnnav.errors import ConfigError, located
from cnnav.model.basins import BasinsMap, basins_map
from cnnav.modelfile import (
    ModelFile,
    check_finished_run,
    check_model,
    load_model,
    resolve_model_path,
)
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

    _check_grid(grid)
    theta = None
    if model is not None:
        check_finished_run(model)
        m = load_model(model)
        config = _fitting_config(m, config, resolve_model_path(model))
        theta = np.asarray(m.sensing.theta, dtype=np.float64)
    rng = np.random.default_rng(config.seed)
    extra = {"grid": grid, "model": str(resolve_model_path(model)) if model else None}
    with Run.create(config, "basins", out, **extra) as run:
        bmap = basins_map(grid, rng, config.rdcnn, theta=theta, progress=progress)
        summary = bmap.summary(config.seed)
        summary["model"] = extra["model"]
        summary["sensing_inputs"] = config.sensing.inputs
        _write_map(run.path, bmap)
        plot_basins(bmap, run.path / "basins.png")
        plot_legend(bmap, run.path / "patterns.png")
        atomic_write_json(run.path / "summary.json", summary)
    return run.path, summary


def two_input_config(config: ExperimentConfig) -> ExperimentConfig:
    """``config`` with ``sensing.inputs: two_obstacle`` (the learning of Fig. 3(b))."""
    data = config.model_dump(mode="json")
    data["sensing"]["inputs"] = "two_obstacle"
    return ExperimentConfig.model_validate(data)


def _fitting_config(m: ModelFile, config: ExperimentConfig, path: Path) -> ExperimentConfig:
    """``config``, or its two-input variant if the model was learned with that one (a
    ``--fig3b`` model read with the default config); else the model's own error."""
    try:
        check_model(m, config, path)
        return config
    except ConfigError:
        if config.sensing.inputs == "two_obstacle":
            raise
        two = two_input_config(config)
        try:
            check_model(m, two, path)
        except ConfigError:
            check_model(m, config, path)  # report the mismatch against the config given
        return two


def fig3b_maps(config: ExperimentConfig, model: ModelFile, grid: int = 41,
               progress=None) -> tuple[BasinsMap, BasinsMap]:
    """The basins maps before (identity SNs) and after learning (``model``'s SN_L, SN_R),
    each from a fresh generator of ``config.seed``: the same x2 draws, so only the learned
    steps differ."""
    before = basins_map(grid, np.random.default_rng(config.seed), config.rdcnn,
                        progress=progress)
    theta = np.asarray(model.sensing.theta, dtype=np.float64)
    after = basins_map(grid, np.random.default_rng(config.seed), config.rdcnn, theta=theta,
                       progress=progress)
    return before, after


#: Fig. 3's pattern counts in the paper: before and after learning
PAPER_FIG3 = (39, 15)


def run_fig3b(config: ExperimentConfig, grid: int = 41, out: Path | None = None,
              progress=None, learn_progress=None, figures: bool = True) -> tuple[Path, dict]:
    """Fig. 3(b) as the paper ran it (§2.3.2): learn with only the L and R obstacle distances
    feeding C(1,4) and C(4,1) (``sensing.inputs: two_obstacle``; ``learning.max_actions``
    long), then the basins map before and after learning.

    Writes ``learn/`` (a learn run: model, curves, figures), ``before/`` and ``after/``
    (codes .npy/.csv, summary.json, patterns.png), ``fig3.png`` (both maps side by side)
    and ``summary.json`` (both counts, the paper's, the learning summary). Returns the run
    directory and the summary."""
    from cnnav.draw.basins import plot_fig3, plot_legend
    from cnnav.jobs.learn import learn, write_learn

    _check_grid(grid)
    cfg = two_input_config(config)
    with Run.create(cfg, "basins", out, grid=grid, fig3b=True) as run:
        with Run.create(cfg, "learn", run.path / "learn", resumed_from=None, first_step=0,
                        robot="sim") as lrun:
            outcome = learn(cfg, progress=learn_progress)
            lsum = write_learn(lrun.path, outcome, figures)
            if outcome.result.interrupted:
                lrun.status = run.status = "interrupted"
        before, after = fig3b_maps(cfg, outcome.model, grid, progress)
        summary = {
            "grid": grid, "seed": cfg.seed, "sensing_inputs": cfg.sensing.inputs,
            "patterns_before": len(before.patterns()), "patterns_after": len(after.patterns()),
            "paper_before": PAPER_FIG3[0], "paper_after": PAPER_FIG3[1],
            "unsettled_before": int((~before.settled).sum()),
            "unsettled_after": int((~after.settled).sum()),
            "learning": lsum.to_json(),
            "figures": [],
        }
        for name, bmap in (("before", before), ("after", after)):
            (run.path / name).mkdir()
            _write_map(run.path / name, bmap)
            atomic_write_json(run.path / name / "summary.json", bmap.summary(cfg.seed))
            if figures:
                plot_legend(bmap, run.path / name / "patterns.png")
        if figures:
            plot_fig3(before, after, run.path / "fig3.png")
            summary["figures"] = ["fig3.png", "before/patterns.png", "after/patterns.png"]
        atomic_write_json(run.path / "summary.json", summary)
    return run.path, summary


#: the largest grid: 1001 x 1001 lattices settle in about half a minute; 100,000 x 100,000
#: was a MemoryError after the run directory was made
MAX_GRID = 1001


def _check_grid(grid: int) -> None:
    if not 2 <= grid <= MAX_GRID:
        raise ConfigError(located("--grid", None, f"must be in 2..{MAX_GRID} (got {grid})"))


def _write_map(out: Path, bmap: BasinsMap) -> None:
    atomic_write_bytes(out / "codes.npy", _npy_bytes(bmap.codes))
    atomic_write_text(out / "codes.csv", _csv(bmap))


def _npy_bytes(arr: np.ndarray) -> bytes:
    import io

    buf = io.BytesIO()
    np.save(buf, arr)
    return buf.getvalue()
