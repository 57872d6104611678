"""``cnnav sweep``: a grid of config overrides x seeds, each (cell, seed) one task: learn, then
the compare protocol's episodes (Tables 2-4, :func:`cnnav.jobs.compare.episode_specs`).

The plan comes from ``--grid KEY=V1,V2`` options or a sweep file (:class:`SweepFile`). The
first cell of the grid, or the file's ``baseline:``, is the baseline cell. Outputs in the run
directory:

* ``plan.json``: the plan (cells, their ids and overrides, every cell's resolved config,
  seeds, metric, baseline), what ``--resume`` checks against;
* ``tasks/<cell-id>/seed-<n>.json``: one file per finished task (the learn summary, the
  model's content and every episode), written atomically by this process as the task ends;
* ``cells/<cell-id>/``: the cell's Tables 2-4 as ``cnnav compare`` writes them (without
  its figures), its ``episodes.json`` and ``summary.json``;
* ``sweep.md``, ``sweep.csv``, ``sweep.json``: every cell's key metrics, mean ± 95 % CI over
  seeds, sorted by the chosen metric, cells wholly better than the baseline marked;
* ``sweep_<metric>.png``: the metric against each swept parameter.

``--resume RUN`` continues a sweep in its own directory, skipping the tasks whose files exist
and parse: a sweep killed at any moment (also SIGKILL) loses at most the tasks in flight.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import re
import signal
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from cnnav.arena import Arena
from cnnav.config import (
    ExperimentConfig,
    YamlRefused,
    _read_yaml,
    config_source,
    load_config,
    yaml_load,
)
from cnnav.errors import CnnavError, ConfigError, Invalid, located, validate_model
from cnnav.evaluation import GainShare, Stat, gain_share, stat
from cnnav.jobs.compare import MAX_SEEDS, episode_specs
from cnnav.jobs.executor import check_executor, make_executor, stop_signals
from cnnav.jobs.learn import LearnSummary, learn
from cnnav.jobs.report import LearnedSeed, number, write_report
from cnnav.jobs.test import EpisodeResult, run_episode
from cnnav.model.policies import POLICIES
from cnnav.modelfile import ModelFile, load_ceiling
from cnnav.robot.placement import check_runnable, load_placed_arena
from cnnav.runs import Run, atomic_write_json, atomic_write_text, check_run_dir

TASK_FORMAT = "cnnav-sweep-task"
PLAN_FORMAT = "cnnav-sweep-plan"
#: the most cells of a sweep's grid, and tasks (cells x seeds): a 10,000-cell grid wrote a
#: 60 MB plan.json, a 2000 x 500 one computed its cells' configs for minutes
MAX_CELLS = 1000
MAX_TASKS = 10_000


@dataclass(frozen=True)
class Metric:
    """A cross-cell metric: its title, whether lower is better, its value for one task."""

    title: str
    lower_is_better: bool


METRICS: dict[str, Metric] = {
    "table4_learned_steps": Metric("Table 4: steps of learned (mean over headings)", True),
    "table4_learned_collisions": Metric("Table 4: collisions of learned (mean over headings)",
                                        True),
    "table2_learned_actions": Metric("Table 2: actions of learned (sum over sequences)", True),
    "table3_learned_collisions": Metric("Table 3: collisions of learned (sum over sequences)",
                                        True),
    "learned_fixed_ratio": Metric("Table 2: learned / fixed actions (sums over sequences)", True),
    "targets_found": Metric("targets found while learning", False),
    "table4_learned_contact_actions": Metric("Table 4: actions in contact of learned (mean "
                                             "over headings)", True),
    "table3_learned_contact_actions": Metric("Table 3: actions in contact of learned (sum "
                                             "over sequences)", True),
    "table5_learned_steps": Metric("Table 5 (third arena): steps of learned (mean over "
                                   "headings; none without test.third_arena)", True),
    "table2_fixed_actions": Metric("Table 2: actions of fixed (sum over sequences)", True),
    "table4_fixed_steps": Metric("Table 4: steps of fixed (mean over headings)", True),
    "table2_ceiling_actions": Metric("Table 2: actions of the ceiling (sum over sequences; "
                                     "none without ceiling.table)", True),
    "table4_ceiling_steps": Metric("Table 4: steps of the ceiling (mean over headings; none "
                                   "without ceiling.table)", True),
    "learn_last_contact": Metric("learning: share of its last 1,000 actions in contact "
                                 "(a run pressed against a wall: 1)", True),
}
DEFAULT_METRIC = "table4_learned_steps"


# --------------------------------------------------------------------------- the sweep file
class SweepFile(BaseModel):
    """A sweep file: the base config (relative to this file; default: configs/default.yaml
    of the working directory), ``set`` overrides of it, the grid (key path -> values), the
    baseline cell (default: the first of the grid), the seeds and the metric to sort by."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    config: str | None = Field(None, description="base config file, relative to this file")
    set: tuple[str, ...] = Field((), description="KEY.PATH=VALUE overrides of the base config")
    grid: dict[str, tuple[Any, ...]] = Field(description="config key path -> values to try")
    baseline: dict[str, Any] | None = Field(None, description="the baseline cell's values")
    seeds: int = Field(5, ge=1, le=MAX_SEEDS,
                       description="seeds per cell (base config's seed, +1, ...)")
    metric: str = Field(DEFAULT_METRIC, description="cross-cell metric to sort by")

    @field_validator("grid")
    @classmethod
    def _grid(cls, v):
        if not v:
            raise ValueError("needs at least one key with values")
        for key, values in v.items():
            if not values:
                raise ValueError(f"{key}: needs at least one value")
            texts = [_value_text(x) for x in values]
            if len(set(texts)) != len(texts):
                raise ValueError(f"{key}: a value is repeated")
        return v

    @field_validator("metric")
    @classmethod
    def _metric(cls, v):
        if v not in METRICS:
            raise ValueError(f"{v!r}: choose {', '.join(METRICS)}")
        return v


def read_sweep_file(path: Path) -> SweepFile:
    """Read and validate a sweep file (one problem per line: file, key, what; exit 2)."""
    path = Path(path)
    data = _read_yaml(path)  # a config's checks: found, a file, readable, YAML, a mapping
    try:
        return validate_model(SweepFile, data)
    except Invalid as exc:
        raise ConfigError(*exc.located(path)) from None


def parse_grid_option(text: str) -> tuple[str, tuple[Any, ...]]:
    """``KEY.PATH=V1,V2,...`` (values as YAML; commas inside brackets stay in the value)."""
    if "=" not in text:
        raise ConfigError(located("--grid", text, "expected KEY.PATH=V1,V2,..."))
    key, raw = text.split("=", 1)
    parts, depth, cur = [], 0, ""
    for ch in raw:
        depth += ch in "[{"
        depth -= ch in "]}"
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    values = []
    for p in parts:
        try:
            values.append(yaml_load(p) if p.strip() else None)
        except yaml.YAMLError:
            values.append(p)
        except YamlRefused as exc:
            raise ConfigError(located("--grid", exc.within(key.strip()), exc.message)) from None
    if not key.strip() or any(v is None for v in values):
        raise ConfigError(located("--grid", text, "expected KEY.PATH=V1,V2,... (no empty value)"))
    return key.strip(), tuple(values)


# --------------------------------------------------------------------------- the plan
def _value_text(v: Any) -> str:
    return json.dumps(v, separators=(",", ":"))


@dataclass(frozen=True)
class Cell:
    """One grid cell: its id (a directory name), label and override values."""

    id: str
    label: str
    values: tuple[tuple[str, Any], ...]

    def overrides(self) -> list[str]:
        return [f"{k}={_value_text(v)}" for k, v in self.values]

    def to_json(self) -> dict:
        return {"id": self.id, "label": self.label, "values": dict(self.values)}


def cell_id(label: str) -> str:
    """A readable, filesystem-safe id: the label, with a short hash when characters had to
    be replaced or it was cut."""
    slug = re.sub(r"[^A-Za-z0-9._=+-]", "_", label.replace(",", "+"))
    if slug != label.replace(",", "+") or len(slug) > 80:
        slug = slug[:80] + "-" + hashlib.sha1(label.encode()).hexdigest()[:8]
    return slug


@dataclass(frozen=True)
class SweepPlan:
    """Every cell with its resolved config, the seeds, the metric and the baseline cell."""

    grid: tuple[tuple[str, tuple[Any, ...]], ...]
    cells: tuple[Cell, ...]
    configs: dict[str, ExperimentConfig]
    seeds: tuple[int, ...]
    metric: str
    baseline: str

    def to_json(self) -> dict:
        return {"format": PLAN_FORMAT, "version": 1,
                "grid": {k: list(v) for k, v in self.grid},
                "cells": [c.to_json() for c in self.cells], "seeds": list(self.seeds),
                "metric": self.metric, "baseline": self.baseline,
                "configs": {cid: c.model_dump(mode="json") for cid, c in self.configs.items()}}

    @classmethod
    def from_json(cls, d: dict) -> SweepPlan:
        cells = tuple(Cell(id=c["id"], label=c["label"], values=tuple(c["values"].items()))
                      for c in d["cells"])
        return cls(grid=tuple((k, tuple(v)) for k, v in d["grid"].items()), cells=cells,
                   configs={cid: ExperimentConfig.model_validate(c)
                            for cid, c in d["configs"].items()},
                   seeds=tuple(d["seeds"]), metric=d["metric"], baseline=d["baseline"])

    def tasks(self) -> list[tuple[str, int]]:
        return [(c.id, s) for c in self.cells for s in self.seeds]


def build_plan(grid: list[tuple[str, tuple[Any, ...]]], *, config: Path | None = None,
               sets: list[str] | tuple[str, ...] = (), seeds: int = 5,
               metric: str = DEFAULT_METRIC, baseline: dict[str, Any] | None = None,
               source: str = "--grid") -> SweepPlan:
    """The cells of ``grid`` (the product of its values, first key slowest), each one's
    config (``config`` with ``sets`` and the cell's overrides; ``source`` names the grid in
    errors), the seeds (the base config's seed and the next ones)."""
    if not 1 <= seeds <= MAX_SEEDS:
        raise CnnavError(f"--seeds: must be in 1..{MAX_SEEDS:,} (got {seeds:,})")
    if metric not in METRICS:
        raise CnnavError(f"--metric: {metric!r}: choose {', '.join(METRICS)}")
    if not grid:
        raise CnnavError("sweep: give a sweep file or at least one --grid KEY=V1,V2")
    keys = [k for k, _ in grid]
    if len(set(keys)) != len(keys):
        raise ConfigError(located(source, None, "a key appears twice in the grid"))
    n_cells = math.prod(len(values) for _, values in grid)
    sizes = " x ".join(str(len(values)) for _, values in grid)
    if n_cells > MAX_CELLS:
        raise ConfigError(located(source, None, f"{n_cells:,} cells ({sizes}); at most "
                                  f"{MAX_CELLS:,}"))
    if n_cells * seeds > MAX_TASKS:
        raise ConfigError(located(source, None, f"{n_cells * seeds:,} tasks ({n_cells:,} "
                                  f"cells x {seeds:,} seeds); at most {MAX_TASKS:,}"))
    combos: list[tuple[tuple[str, Any], ...]] = [()]
    for key, values in grid:
        combos = [c + ((key, v),) for c in combos for v in values]
    base = load_config(config, list(sets))
    cells, configs = [], {}
    for combo in combos:
        label = ",".join(f"{k}={_value_text(v)}" for k, v in combo)
        cell = Cell(id=cell_id(label), label=label, values=combo)
        try:
            overrides = [*sets, *cell.overrides()]
            configs[cell.id] = load_config(config, overrides)
            # what a run of it needs (as `cnnav config validate`): before anything is made
            check_runnable(configs[cell.id], config_source(config),
                           overridden=[o.split("=", 1)[0].strip() for o in overrides])
        except ConfigError as exc:
            raise ConfigError(*[p.replace("--set: ", f"{source}: ", 1) for p in exc.problems]
                              ) from None
        cells.append(cell)
    first = cells[0].id
    if baseline is not None:
        if set(baseline) != set(keys):
            raise ConfigError(located(source, "baseline", f"must give a value for each grid "
                                      f"key ({', '.join(keys)})"))
        label = ",".join(f"{k}={_value_text(baseline[k])}" for k in keys)
        match = [c for c in cells if c.label == label]
        if not match:
            raise ConfigError(located(source, "baseline", f"{label} is not a cell of the grid"))
        first = match[0].id
    return SweepPlan(grid=tuple(grid), cells=tuple(cells), configs=configs,
                     seeds=tuple(base.seed + i for i in range(seeds)), metric=metric,
                     baseline=first)


def plan_from_file(path: Path, *, config: Path | None = None, sets=(), seeds: int | None = None,
                   metric: str | None = None) -> SweepPlan:
    """The plan of a sweep file; ``config``, ``sets`` (added), ``seeds`` and ``metric``
    given on the command line win over the file's."""
    f = read_sweep_file(path)
    base = config if config is not None else (
        (Path(path).parent / f.config) if f.config is not None else None)
    return build_plan(list(f.grid.items()), config=base, sets=[*f.set, *sets],
                      seeds=seeds or f.seeds, metric=metric or f.metric, baseline=f.baseline,
                      source=f"{path}: grid")


def load_plan(run_dir: Path) -> SweepPlan:
    p = Path(run_dir) / "plan.json"
    try:
        d = json.loads(p.read_text())
    except (OSError, ValueError):
        raise ConfigError(located(run_dir, None, "not a sweep run (no readable plan.json)")) from None
    if not isinstance(d, dict) or d.get("format") != PLAN_FORMAT:
        raise ConfigError(located(p, "format", "not a cnnav sweep plan"))
    return SweepPlan.from_json(d)


def check_same_plan(stored: SweepPlan, given: SweepPlan, run_dir: Path) -> None:
    """Refuse to resume ``run_dir`` with arguments that give another plan."""
    a, b = stored.to_json(), given.to_json()
    differ = [k for k in a if a[k] != b[k]]
    if differ:
        raise CnnavError(f"--resume {run_dir}: the arguments give another plan than the run's "
                         f"({', '.join(differ)} differ); give --resume alone to continue it")


# --------------------------------------------------------------------------- one task
@dataclass(frozen=True)
class TaskResult:
    """One (cell, seed): the learn summary, the learned model and every episode."""

    cell: str
    seed: int
    learn: LearnSummary
    model: ModelFile
    episodes: tuple[EpisodeResult, ...]

    def to_json(self) -> dict:
        return {"format": TASK_FORMAT, "version": 1, "cell": self.cell, "seed": self.seed,
                "learn": self.learn.to_json(), "model": self.model.model_dump(mode="json"),
                "episodes": [e.to_json() for e in self.episodes]}

    @classmethod
    def from_json(cls, d: dict) -> TaskResult:
        if d.get("format") != TASK_FORMAT:
            raise ValueError("not a sweep task")
        return cls(cell=d["cell"], seed=d["seed"], learn=LearnSummary.from_json(d["learn"]),
                   model=ModelFile.model_validate(d["model"]),
                   episodes=tuple(EpisodeResult.from_json(e) for e in d["episodes"]))

    def without_timing(self) -> TaskResult:
        """What a rerun (on any executor) must reproduce: no wall-clock times."""
        return replace(self, learn=replace(self.learn, wall_s=0.0, actions_per_s=None),
                       episodes=tuple(e.without_timing() for e in self.episodes))


def task_path(run_dir: Path, cell: str, seed: int) -> Path:
    return Path(run_dir) / "tasks" / cell / f"seed-{seed}.json"


def sweep_task(cell: str, config: ExperimentConfig, seed: int) -> TaskResult:
    """Learn with ``config`` and ``seed``, then drive the compare protocol's episodes."""
    cfg = config.model_copy(update={"seed": seed})
    outcome = learn(cfg)
    if outcome.result.interrupted:
        raise KeyboardInterrupt
    episodes = []
    ref = f"tasks/{cell}/seed-{seed}.json"
    arenas: dict[str, Arena] = {}  # each arena file read once
    # the ceiling's episodes too, with ceiling.table (its share of the gain)
    ceiling = load_ceiling(cfg.ceiling.table) if cfg.ceiling.table is not None else None
    for spec in episode_specs(cfg, seed, ref):
        kind = POLICIES[spec.policy]
        model = outcome.model if kind.uses_model else ceiling if kind.uses_ceiling else None
        if spec.arena not in arenas:
            arenas[spec.arena] = load_placed_arena(spec.arena, cfg.robot.body)
        result, _ = run_episode(cfg, spec, model=model, arena=arenas[spec.arena])
        if result.stop_reason == "interrupted":
            raise KeyboardInterrupt
        if result.error is not None:
            raise CnnavError(f"{cell} seed {seed}: {result.error}")
        episodes.append(result)
    return TaskResult(cell=cell, seed=seed, learn=outcome.summary, model=outcome.model,
                      episodes=tuple(episodes))


def read_task(path: Path) -> TaskResult | None:
    """A finished task's result, or None if its file is missing or does not parse."""
    try:
        return TaskResult.from_json(json.loads(Path(path).read_text()))
    except (OSError, ValueError, KeyError, TypeError, ValidationError):
        return None


# --------------------------------------------------------------------------- the tables
def task_metrics(t: TaskResult, sequences) -> dict[str, float]:
    """Every :data:`METRICS` value of one task (collisions: contact events; nan for a table
    the task has no episode of, e.g. Table 5 without a third arena)."""
    def of(policy, seq_filter):
        return [e for e in t.episodes if e.spec.policy == policy and seq_filter(e)]

    in_seqs = lambda e: e.spec.sequence_name in sequences  # noqa: E731
    t4 = lambda e: e.spec.sequence_name == "table4"  # noqa: E731
    t5 = lambda e: e.spec.sequence_name == "table5"  # noqa: E731
    learned, fixed = of("learned", in_seqs), of("fixed", in_seqs)
    l4, l5, f4 = of("learned", t4), of("learned", t5), of("fixed", t4)
    l_act, f_act = sum(e.actions for e in learned), sum(e.actions for e in fixed)
    ceiling = of("ceiling", in_seqs)
    return {
        "table4_learned_steps": stat(e.actions for e in l4).mean,
        "table4_learned_collisions": stat(e.collisions for e in l4).mean,
        "table2_learned_actions": float(l_act),
        "table3_learned_collisions": float(sum(e.collisions for e in learned)),
        "learned_fixed_ratio": l_act / f_act if f_act else math.nan,
        "targets_found": float(t.learn.targets_found),
        "table4_learned_contact_actions": stat(e.contact_actions for e in l4).mean,
        "table3_learned_contact_actions": float(sum(e.contact_actions for e in learned)),
        "table5_learned_steps": stat(e.actions for e in l5).mean,
        "table2_fixed_actions": float(f_act),
        "table4_fixed_steps": stat(e.actions for e in f4).mean,
        "table2_ceiling_actions": float(sum(e.actions for e in ceiling)) if ceiling else math.nan,
        "table4_ceiling_steps": stat(e.actions for e in of("ceiling", t4)).mean,
        "learn_last_contact": _last_contact(t.learn),
    }


def _last_contact(summary: LearnSummary) -> float:
    """The share of a learning run's last 1,000 actions (its last window; nan in a summary
    without actions in contact) spent in contact."""
    w = summary.per_1000_actions[-1] if summary.per_1000_actions else None
    if w is None or w.contact_actions is None or not w.actions:
        return math.nan
    return w.contact_actions / w.actions


@dataclass(frozen=True)
class SweepRow:
    """A cell's row: every metric's stats over its finished seeds; ``better``: its CI of the
    sort metric lies wholly on the better side of the baseline's."""

    cell: Cell
    seeds: tuple[int, ...]
    metrics: dict[str, Stat]
    baseline: bool
    better: bool
    #: learned's share of the ceiling's gain (:func:`~cnnav.evaluation.gain_share`) in
    #: Tables 2 and 4, from the tasks' sums and means (none without the ceiling's episodes)
    shares: dict[str, GainShare] = field(default_factory=dict)

    def to_json(self) -> dict:
        return {"cell": self.cell.id, "label": self.cell.label, "values": dict(self.cell.values),
                "seeds": list(self.seeds), "baseline": self.baseline, "better": self.better,
                "metrics": {k: s.as_dict() for k, s in self.metrics.items()},
                "shares": {t: g.as_dict() for t, g in self.shares.items()}}


def wholly_better(a: Stat, b: Stat, lower_is_better: bool) -> bool:
    """Whether ``a``'s 95 % CI lies wholly on the better side of ``b``'s (two seeds each at
    least: one seed has no interval)."""
    if a.n < 2 or b.n < 2 or not (math.isfinite(a.mean) and math.isfinite(b.mean)):
        return False
    if lower_is_better:
        return a.mean + a.ci95 < b.mean - b.ci95
    return a.mean - a.ci95 > b.mean + b.ci95


def sweep_rows(plan: SweepPlan, results: dict[tuple[str, int], TaskResult]) -> list[SweepRow]:
    """One row per cell, sorted by the plan's metric (better first; cells without a finished
    task last)."""
    m = METRICS[plan.metric]
    stats, shares = {}, {}
    for c in plan.cells:
        seqs = list(plan.configs[c.id].test.sequences)
        per = [task_metrics(results[(c.id, s)], seqs) for s in plan.seeds
               if (c.id, s) in results]
        # a metric a task has none of (nan) is left out of its stats
        stats[c.id] = {k: stat(p[k] for p in per if math.isfinite(p[k])) for k in METRICS}
        shares[c.id] = {}
        for t, (f, lv, b) in (("table2", ("table2_fixed_actions", "table2_learned_actions",
                                          "table2_ceiling_actions")),
                              ("table4", ("table4_fixed_steps", "table4_learned_steps",
                                          "table4_ceiling_steps"))):
            ok = [p for p in per if all(math.isfinite(p[k]) for k in (f, lv, b))]
            if ok:
                shares[c.id][t] = gain_share(*([p[k] for p in ok] for k in (f, lv, b)))
    base = stats[plan.baseline][plan.metric]
    rows = [SweepRow(cell=c, seeds=tuple(s for s in plan.seeds if (c.id, s) in results),
                     metrics=stats[c.id], baseline=c.id == plan.baseline,
                     better=wholly_better(stats[c.id][plan.metric], base, m.lower_is_better),
                     shares=shares[c.id])
            for c in plan.cells]

    def key(r):
        v = r.metrics[plan.metric].mean
        return (not math.isfinite(v), v if m.lower_is_better else -v)

    return sorted(rows, key=key)


def _cell_text(s: Stat, digits: int) -> str:
    if s.n == 0:
        return "–"
    return f"{s.mean:.{digits}f}" if s.n == 1 else f"{s.mean:.{digits}f} ± {s.ci95:.{digits}f}"


SHORT = {"table4_learned_steps": "T4 steps (L)", "table4_learned_collisions": "T4 coll. (L)",
         "table2_learned_actions": "T2 actions (L)", "table3_learned_collisions": "T3 coll. (L)",
         "learned_fixed_ratio": "L/F actions", "targets_found": "targets (learn)",
         "table4_learned_contact_actions": "T4 in contact (L)",
         "table3_learned_contact_actions": "T3 in contact (L)",
         "table5_learned_steps": "T5 steps (L)", "table2_fixed_actions": "T2 actions (F)",
         "table4_fixed_steps": "T4 steps (F)", "table2_ceiling_actions": "T2 actions (C)",
         "table4_ceiling_steps": "T4 steps (C)", "learn_last_contact": "contact, last 1000"}


#: the ratios among the metrics (three decimals)
SHARES = ("learned_fixed_ratio", "learn_last_contact")


def sweep_markdown(plan: SweepPlan, rows: list[SweepRow]) -> str:
    m = METRICS[plan.metric]
    order = [plan.metric, *[k for k in METRICS if k != plan.metric]]
    head = ["#", "cell", "seeds", *[SHORT[k] for k in order], "vs baseline"]
    lines = [f"### Sweep: sorted by {m.title} ({'lower' if m.lower_is_better else 'higher'} is "
             f"better), mean ± 95 % CI over seeds", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for i, r in enumerate(rows, 1):
        mark = "baseline" if r.baseline else ("**better**" if r.better else "")
        vals = [_cell_text(r.metrics[k], 3 if k in SHARES else 1) for k in order]
        lines.append("| " + " | ".join([str(i), f"`{r.cell.label}`",
                                        f"{len(r.seeds)}/{len(plan.seeds)}", *vals, mark]) + " |")
    shares = [(r, *(r.shares.get(t) for t in ("table2", "table4"))) for r in rows]
    if any(a or b for _, a, b in shares):
        lines += ["", "Learned's share of the ceiling's gain over fixed, (F − L) / (F − C) of the "
                  "means over seeds, 95 % bootstrap interval over seeds:", "",
                  "| cell | Table 2 (actions) | Table 4 (steps) |", "|---|---|---|"]
        lines += [f"| `{r.cell.label}` | {a.text() if a else '–'} | {b.text() if b else '–'} |"
                  for r, a, b in shares]
    lines += ["", f"*better*: the cell's 95 % CI of {SHORT[plan.metric]} lies wholly on the "
              "better side of the baseline cell's. T2/T3: sums over the sequences of the "
              "learned policy; T4, T5: mean over the headings; coll.: contact events, in contact: "
              "actions in contact; L/F: learned over fixed actions in Table 2; targets: found "
              "while learning."]
    return "\n".join(lines) + "\n"


def sweep_csv(plan: SweepPlan, rows: list[SweepRow]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    keys = [k for k, _ in plan.grid]
    w.writerow(["cell", *keys, "seeds", "baseline", "better",
                *[f"{m}_{x}" for m in METRICS for x in ("mean", "ci95", "n")]])
    for r in rows:
        vals = dict(r.cell.values)
        w.writerow([r.cell.id, *[_value_text(vals[k]) for k in keys], len(r.seeds),
                    int(r.baseline), int(r.better),
                    *[v for m in METRICS for v in (number(r.metrics[m].mean, ".6g"),
                                                   number(r.metrics[m].ci95, ".6g"),
                                                   r.metrics[m].n)]])
    return buf.getvalue()


@dataclass(frozen=True)
class SweepSummary:
    """What a sweep did: the plan, the rows, the tasks done (of all), the figure, and the
    signal that stopped it early (None: it ran to the end)."""

    plan: SweepPlan
    rows: list[SweepRow]
    tasks_done: int
    tasks_total: int
    figure: str | None
    interrupted: signal.Signals | None = None

    def to_json(self) -> dict:
        m = METRICS[self.plan.metric]
        return {"metric": self.plan.metric, "metric_title": m.title,
                "lower_is_better": m.lower_is_better, "baseline": self.plan.baseline,
                "seeds": list(self.plan.seeds),
                "cells": {c.id: c.to_json() for c in self.plan.cells},
                "tasks_done": self.tasks_done, "tasks_total": self.tasks_total,
                "rows": [r.to_json() for r in self.rows], "figure": self.figure}


def write_sweep_report(out: Path, plan: SweepPlan, results: dict[tuple[str, int], TaskResult],
                       figures: bool = True) -> SweepSummary:
    """Per-cell Tables 2-4 (``cells/<id>/``), the cross-cell table and (unless not
    ``figures``) its figure."""
    for c in plan.cells:
        done = [results[(c.id, s)] for s in plan.seeds if (c.id, s) in results]
        if not done:
            continue
        learned = {t.seed: LearnedSeed(model=f"tasks/{c.id}/seed-{t.seed}.json", summary=t.learn)
                   for t in done}
        episodes = [e for t in done for e in t.episodes]
        (out / "cells" / c.id).mkdir(parents=True, exist_ok=True)
        write_report(out / "cells" / c.id, plan.configs[c.id], episodes, {}, learned,
                     [t.seed for t in done], None, figures=False)
    rows = sweep_rows(plan, results)
    atomic_write_text(out / "sweep.md", sweep_markdown(plan, rows))
    atomic_write_text(out / "sweep.csv", sweep_csv(plan, rows))
    figure = None
    if results and figures:
        from cnnav.draw.sweep import plot_sweep

        figure = plot_sweep(plan, rows, out / f"sweep_{plan.metric}.png",
                            METRICS[plan.metric]).name
        if len(plan.grid) == 1 and all(isinstance(v, int | float) and not isinstance(v, bool)
                                       for v in plan.grid[0][1]):
            from cnnav.draw.sweep import plot_policies

            plot_policies(plan, rows, out / "sweep_policies.png")
    summary = SweepSummary(plan=plan, rows=rows, tasks_done=len(results),
                           tasks_total=len(plan.tasks()), figure=figure)
    atomic_write_json(out / "sweep.json", summary.to_json())
    return summary


# --------------------------------------------------------------------------- the job
def run_sweep(plan: SweepPlan | None, *, out: Path | None = None, resume: Path | None = None,
              jobs: int | None = None, executor: str = "local", address: str | None = None,
              progress=None, figures: bool = True) -> tuple[Path, SweepSummary]:
    """Run the plan's tasks not yet finished, writing each task's file as it ends, then the
    tables and (unless not ``figures``) the cross-cell figure. ``resume``: continue that sweep
    run in its directory (``plan`` None: the run's own; else it must be the same). SIGINT and
    SIGTERM stop the workers at once (the tasks in flight are lost), keep what finished and
    write its tables."""
    check_executor(executor, jobs, address)
    if resume is not None:
        stored = load_plan(check_run_dir(resume, "--resume"))
        if plan is not None:
            check_same_plan(stored, plan, resume)
        plan = stored
        run = Run.reopen(Path(resume), "sweep")
    else:
        if plan is None:
            raise CnnavError("sweep: no plan (give a sweep file, --grid or --resume RUN)")
        base = plan.configs[plan.cells[0].id]
        run = Run.create(base, "sweep", out, cells=len(plan.cells), seeds=list(plan.seeds),
                         executor=executor)
    with run, stop_signals() as got:  # from here on a signal marks the run interrupted
        if resume is None:
            atomic_write_json(run.path / "plan.json", plan.to_json())
        results: dict[tuple[str, int], TaskResult] = {}
        for cell, seed in plan.tasks():
            t = read_task(task_path(run.path, cell, seed))
            if t is not None and t.cell == cell and t.seed == seed:
                results[(cell, seed)] = t
        total = len(plan.tasks())
        if progress:
            progress(len(results), total, "resumed" if results else "starting")
        try:
            with make_executor(executor, jobs, address) as ex:
                for cell, seed in plan.tasks():
                    if (cell, seed) not in results:
                        ex.submit((cell, seed), sweep_task, cell, plan.configs[cell], seed)
                for (cell, seed), res in ex.as_completed():
                    atomic_write_json(task_path(run.path, cell, seed), res.to_json())
                    results[(cell, seed)] = res
                    if progress:
                        progress(len(results), total, f"{cell} seed {seed}")
        except KeyboardInterrupt:
            run.status = "interrupted"
        summary = write_sweep_report(run.path, plan, results, figures)
        if run.status == "interrupted":
            summary = replace(summary, interrupted=got["signal"] or signal.SIGINT)
    return run.path, summary

