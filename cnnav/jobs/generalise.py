"""``cnnav generalise``: Table 4's protocol over a family of generated arenas (Table 6).

The paper's claim that the learned modulation generalises to an arena it never saw (§4.3,
Fig. 9, Table 4) is tested over a distribution of arenas instead of one: the arenas of a family
of :mod:`cnnav.generator` (``validation``: seeds 1000-1019, for choices; ``test``: 2000-2049,
reported once). Per seed (the run's seeds: config seed, +1, ...) the motor map learns once in
the learning arena, as ``cnnav compare`` does; then random, fixed, learned and the ceiling
(``ceiling.table``) drive each arena's own sequence from every initial heading of
``test.headings_deg``, capped at ``test.max_actions`` (Table 4's protocol).

Each (arena, policy, seed) is one task, each learning run one; a task's result is written as
it ends (``tasks/``), so ``--resume RUN`` goes on after a kill, skipping what is there, as
``cnnav sweep`` does. Outputs: ``plan.json``, ``arenas/`` (the family's files, as generated),
``table6.{md,csv,json}`` (a row per arena: steps and contact events per policy, mean ± 95 %
CI over seeds of the per-seed means over headings, L/F, whether learned beats fixed beyond the
CIs; summary rows: the share of arenas where learned is better, where it is worse, the median
L/F with a bootstrap interval over the arenas), ``lf.png`` (the distribution of L/F) and
``arenas.png`` (a contact sheet of the arenas coloured by outcome).
"""

from __future__ import annotations

import csv
import io
import json
import signal
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from cnnav.config import ExperimentConfig
from cnnav.errors import CnnavError, ConfigError, located
from cnnav.evaluation import stat
from cnnav.generator import family_seeds, generate
from cnnav.jobs.executor import check_executor, make_executor, stop_signals
from cnnav.jobs.learn import LearnSummary, learn
from cnnav.jobs.test import EpisodeResult, EpisodeSpec, run_episode
from cnnav.modelfile import CeilingFile, ModelFile, load_ceiling
from cnnav.robot.placement import load_placed_arena
from cnnav.runs import Run, atomic_write_json, atomic_write_text

PLAN_FORMAT = "cnnav-generalise-plan"
#: the compared policies, in column order (the ceiling only with ceiling.table)
POLICIES = ("random", "fixed", "learned", "ceiling")
#: the most arenas and seeds a run takes (a plan and its tasks must stay small)
MAX_ARENAS, MAX_SEEDS = 200, 50


# --------------------------------------------------------------------------- the plan
@dataclass(frozen=True)
class GeneralisePlan:
    """The family, its arena seeds (the first ``--arenas`` of it), the run's seeds, the
    compared policies and the config."""

    family: str
    arena_seeds: tuple[int, ...]
    seeds: tuple[int, ...]
    policies: tuple[str, ...]
    config: ExperimentConfig

    def to_json(self) -> dict:
        return {"format": PLAN_FORMAT, "version": 1, "family": self.family,
                "arena_seeds": list(self.arena_seeds), "seeds": list(self.seeds),
                "policies": list(self.policies), "config": self.config.model_dump(mode="json")}

    @classmethod
    def from_json(cls, d: dict) -> GeneralisePlan:
        return cls(family=d["family"], arena_seeds=tuple(d["arena_seeds"]),
                   seeds=tuple(d["seeds"]), policies=tuple(d["policies"]),
                   config=ExperimentConfig.model_validate(d["config"]))

    def tasks(self) -> list[tuple[int, str, int]]:
        """(arena seed, policy, seed) of every episode task."""
        return [(a, p, s) for a in self.arena_seeds for p in self.policies for s in self.seeds]


def make_plan(config: ExperimentConfig, family: str, seeds: int = 5,
              arenas: int | None = None) -> GeneralisePlan:
    """The plan of a run: ``seeds`` seeds from the config's, the first ``arenas`` arenas of
    the family (all by default)."""
    all_seeds = family_seeds(family)
    if not 1 <= seeds <= MAX_SEEDS:
        raise CnnavError(f"--seeds: must be 1..{MAX_SEEDS} (got {seeds})")
    n = len(all_seeds) if arenas is None else arenas
    if not 1 <= n <= min(len(all_seeds), MAX_ARENAS):
        raise CnnavError(f"--arenas: the {family} family has {len(all_seeds)} arenas "
                         f"(got {arenas})")
    policies = POLICIES if config.ceiling.table is not None else POLICIES[:3]
    if config.ceiling.table is not None:
        load_ceiling(config.ceiling.table)  # a bad table: before anything is written
    return GeneralisePlan(family, tuple(all_seeds[:n]),
                          tuple(config.seed + i for i in range(seeds)), policies, config)


def arena_path(run_dir: Path, arena_seed: int) -> Path:
    return Path(run_dir) / "arenas" / f"{arena_seed}.yaml"


def write_family(family: str, out: Path, kind: str | None = None, tries: int = 200,
                 seeds=None) -> list[Path]:
    """Generate the arenas of ``family`` (or just ``seeds``) into the new directory ``out``
    (it must not exist or be empty), one ``<seed>.yaml`` each; returns the files."""
    seeds = family_seeds(family) if seeds is None else seeds
    gens = [generate(s, kind, tries) for s in seeds]  # all of them before anything is written
    if Path(out).exists() and (not Path(out).is_dir() or any(Path(out).iterdir())):
        raise CnnavError(f"--out {out}: exists and is not an empty directory")
    Path(out).mkdir(parents=True, exist_ok=True)
    paths = []
    for g in gens:
        p = Path(out) / f"{g.seed}.yaml"
        atomic_write_text(p, g.yaml())
        paths.append(p)
    return paths


# --------------------------------------------------------------------------- the tasks
def learn_task(config: ExperimentConfig, seed: int) -> tuple[LearnSummary, ModelFile]:
    """A seed's learning run in the learning arena."""
    outcome = learn(config.model_copy(update={"seed": seed}))
    if outcome.result.interrupted:
        raise KeyboardInterrupt
    return outcome.summary, outcome.model


def arena_task(config: ExperimentConfig, path: str, policy: str, seed: int,
               content: ModelFile | CeilingFile | None) -> list[EpisodeResult]:
    """Table 4's protocol in the arena ``path`` for ``policy`` on ``seed``: the arena's own
    sequence from every heading."""
    cfg = config.model_copy(update={"seed": seed})
    arena = load_placed_arena(path, cfg.robot.body)
    out = []
    for h in cfg.test.headings_deg:
        spec = EpisodeSpec(policy=policy, sequence_name="table6", sequence=arena.default_sequence(),
                           arena=path, seed=seed, heading_deg=float(h),
                           max_actions=cfg.test.max_actions)
        res, _ = run_episode(cfg, spec, model=content, arena=arena)
        if res.stop_reason == "interrupted":
            raise KeyboardInterrupt
        out.append(res)
    return out


def _task_file(run_dir: Path, arena_seed: int, policy: str, seed: int) -> Path:
    return Path(run_dir) / "tasks" / str(arena_seed) / f"{policy}-seed-{seed}.json"


def _learn_file(run_dir: Path, seed: int) -> Path:
    return Path(run_dir) / "tasks" / "learn" / f"seed-{seed}.json"


def _read(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


# --------------------------------------------------------------------------- the table
@dataclass(frozen=True)
class PolicyCell:
    """A policy in one arena: steps and contact events (mean and 95 % CI over seeds of the
    per-seed means over headings), the share of its episodes that finished."""

    steps: float
    steps_ci95: float | None
    collisions: float
    collisions_ci95: float | None
    finished: float
    seeds: int


@dataclass(frozen=True)
class ArenaRow:
    """One arena of Table 6: its seed and kind, each policy's cell, learned over fixed
    (``lf``, of the means) and the verdict: ``better`` (learned's CI wholly below fixed's),
    ``worse`` (wholly above) or ``level``."""

    arena_seed: int
    kind: str
    targets: int
    cells: dict[str, PolicyCell]
    lf: float | None
    verdict: str


def _cell(eps: list[EpisodeResult]) -> PolicyCell:
    seeds = sorted({e.spec.seed for e in eps})
    steps = stat(stat(e.actions for e in eps if e.spec.seed == s).mean for s in seeds)
    coll = stat(stat(e.collisions for e in eps if e.spec.seed == s).mean for s in seeds)
    return PolicyCell(steps.mean, steps.ci95, coll.mean, coll.ci95,
                      sum(e.finished for e in eps) / len(eps), len(seeds))


def verdict(learned: PolicyCell, fixed: PolicyCell) -> str:
    """better / worse / level: whether learned's steps CI lies wholly below (above) fixed's
    (one seed: no interval, level)."""
    if learned.steps_ci95 is None or fixed.steps_ci95 is None:
        return "level"
    if learned.steps + learned.steps_ci95 < fixed.steps - fixed.steps_ci95:
        return "better"
    if learned.steps - learned.steps_ci95 > fixed.steps + fixed.steps_ci95:
        return "worse"
    return "level"


def arena_rows(plan: GeneralisePlan, results: dict, kinds: dict[int, tuple[str, int]]
               ) -> list[ArenaRow]:
    """A row per arena with every policy's episodes."""
    rows = []
    for a in plan.arena_seeds:
        cells = {}
        for p in plan.policies:
            eps = [e for s in plan.seeds for e in results.get((a, p, s), ())]
            if eps:
                cells[p] = _cell(eps)
        if "learned" in cells and "fixed" in cells:
            lf = cells["learned"].steps / cells["fixed"].steps
            v = verdict(cells["learned"], cells["fixed"])
        else:
            lf, v = None, "level"
        kind, n = kinds[a]
        rows.append(ArenaRow(a, kind, n, cells, lf, v))
    return rows


@dataclass(frozen=True)
class Table6Summary:
    """Over the arenas with both learned and fixed: how many, the shares where learned is
    better and worse beyond the CIs, the median L/F and its 95 % bootstrap interval over
    the arenas (resampled with a generator seeded 0), the median L/C (learned over the
    ceiling), and each policy's share of finished episodes."""

    arenas: int
    better: float
    worse: float
    median_lf: float | None
    median_lf_lo: float | None
    median_lf_hi: float | None
    median_lc: float | None
    finished: dict[str, float] = field(default_factory=dict)


def summarise(rows: list[ArenaRow], resamples: int = 2000) -> Table6Summary:
    """:class:`Table6Summary` of the rows."""
    done = [r for r in rows if r.lf is not None]
    n = len(done)
    fin = {}
    for r in rows:
        for p, c in r.cells.items():
            fin.setdefault(p, []).append(c.finished)
    finished = {p: float(np.mean(v)) for p, v in fin.items()}
    if not n:
        return Table6Summary(0, 0.0, 0.0, None, None, None, None, finished)
    lf = np.array([r.lf for r in done])
    idx = np.random.default_rng(0).integers(0, n, size=(resamples, n))
    lo, hi = np.percentile(np.median(lf[idx], axis=1), [2.5, 97.5])
    lc = [r.cells["learned"].steps / r.cells["ceiling"].steps for r in done
          if "ceiling" in r.cells]
    return Table6Summary(
        arenas=n, better=sum(r.verdict == "better" for r in done) / n,
        worse=sum(r.verdict == "worse" for r in done) / n, median_lf=float(np.median(lf)),
        median_lf_lo=float(lo), median_lf_hi=float(hi),
        median_lc=float(np.median(lc)) if lc else None, finished=finished)


def _ci(mean: float, ci: float | None) -> str:
    return f"{mean:.1f}" if ci is None else f"{mean:.1f} ± {ci:.1f}"


def table6_markdown(plan: GeneralisePlan, rows: list[ArenaRow], s: Table6Summary) -> str:
    pols = plan.policies
    lines = [f"### Table 6: Table 4's protocol over the {plan.family} family "
             f"({len(rows)} arenas, seeds {plan.seeds[0]}-{plan.seeds[-1]}; steps and contact "
             "events, mean ± 95 % CI over seeds)", ""]
    if s.arenas:
        lines += [f"- learned beats fixed beyond the CI in **{s.better:.0%}** of the arenas, "
                  f"loses in **{s.worse:.0%}** (of {s.arenas});",
                  f"- median learned / fixed steps **{s.median_lf:.2f}** (95 % bootstrap "
                  f"interval over arenas {s.median_lf_lo:.2f}-{s.median_lf_hi:.2f})"
                  + (f"; median learned / ceiling {s.median_lc:.2f}" if s.median_lc else "")
                  + ";",
                  "- finished episodes: " + ", ".join(f"{p} {v:.0%}"
                                                      for p, v in s.finished.items()) + ".", ""]
    head = (["arena", "kind", "targets"] + [f"{p} steps" for p in pols]
            + [f"{p} coll." for p in pols] + ["L/F", "learned vs fixed"])
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        steps = [_ci(r.cells[p].steps, r.cells[p].steps_ci95) if p in r.cells else "–"
                 for p in pols]
        coll = [_ci(r.cells[p].collisions, r.cells[p].collisions_ci95) if p in r.cells else "–"
                for p in pols]
        lf = "–" if r.lf is None else f"{r.lf:.2f}"
        mark = {"better": "**better**", "worse": "worse", "level": "level"}[r.verdict]
        lines.append("| " + " | ".join([str(r.arena_seed), r.kind, str(r.targets), *steps,
                                        *coll, lf, mark]) + " |")
    return "\n".join(lines) + "\n"


def table6_csv(plan: GeneralisePlan, rows: list[ArenaRow]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["arena_seed", "kind", "targets", "policy", "steps_mean", "steps_ci95",
                "collisions_mean", "collisions_ci95", "finished", "seeds", "lf", "verdict"])
    for r in rows:
        for p, c in r.cells.items():
            w.writerow([r.arena_seed, r.kind, r.targets, p, f"{c.steps:.6g}",
                        "" if c.steps_ci95 is None else f"{c.steps_ci95:.6g}",
                        f"{c.collisions:.6g}",
                        "" if c.collisions_ci95 is None else f"{c.collisions_ci95:.6g}",
                        f"{c.finished:.4g}", c.seeds,
                        "" if r.lf is None else f"{r.lf:.6g}", r.verdict])
    return buf.getvalue()


@dataclass(frozen=True)
class GeneraliseSummary:
    """What a run did: its plan, rows, summary, tasks done (of all) and the signal that
    stopped it early (None: it ran to the end)."""

    plan: GeneralisePlan
    rows: list[ArenaRow]
    summary: Table6Summary
    tasks_done: int
    tasks_total: int
    learning: dict[int, LearnSummary]
    interrupted: signal.Signals | None = None

    def to_json(self) -> dict:
        return {"family": self.plan.family, "arena_seeds": list(self.plan.arena_seeds),
                "seeds": list(self.plan.seeds), "policies": list(self.plan.policies),
                "summary": asdict(self.summary), "tasks_done": self.tasks_done,
                "tasks_total": self.tasks_total,
                "rows": [asdict(r) for r in self.rows],
                "learning": {str(s): v.to_json() for s, v in sorted(self.learning.items())}}


# --------------------------------------------------------------------------- the job
def _kinds(run_dir: Path, plan: GeneralisePlan) -> dict[int, tuple[str, int]]:
    out = {}
    for a in plan.arena_seeds:
        arena = load_placed_arena(str(arena_path(run_dir, a)), plan.config.robot.body)
        kind = arena.name.rsplit("(", 1)[-1].rstrip(")") if "(" in arena.name else "?"
        out[a] = (kind, len(arena.targets))
    return out


def write_generalise_report(run_dir: Path, plan: GeneralisePlan, results: dict,
                            learned: dict[int, LearnSummary], figures: bool = True
                            ) -> GeneraliseSummary:
    """Table 6 and its figures from the tasks done."""
    rows = arena_rows(plan, results, _kinds(run_dir, plan))
    s = summarise(rows)
    atomic_write_text(run_dir / "table6.md", table6_markdown(plan, rows, s))
    atomic_write_text(run_dir / "table6.csv", table6_csv(plan, rows))
    out = GeneraliseSummary(plan, rows, s, len(results), len(plan.tasks()), learned)
    atomic_write_json(run_dir / "table6.json", out.to_json())
    if figures and any(r.lf is not None for r in rows):
        from cnnav.draw.generalise import plot_contact_sheet, plot_lf

        body = plan.config.robot.body
        plot_lf(rows, s, run_dir / "lf.png", plan.family)
        plot_contact_sheet([load_placed_arena(str(arena_path(run_dir, r.arena_seed)), body)
                            for r in rows], body, rows, run_dir / "arenas.png")
    return out


def run_generalise(config: ExperimentConfig | None, *, family: str = "validation",
                   seeds: int = 5, arenas: int | None = None, out: Path | None = None,
                   resume: Path | None = None, jobs: int | None = None,
                   executor: str = "local", address: str | None = None, progress=None,
                   figures: bool = True) -> tuple[Path, GeneraliseSummary]:
    """Run (or, with ``resume``, continue) Table 6 (see the module docstring). SIGINT and
    SIGTERM stop the workers at once (the tasks in flight are lost), keep what finished and
    write its table; the summary's ``interrupted`` says which signal."""
    check_executor(executor, jobs, address)
    if resume is not None:
        d = _read(Path(resume) / "plan.json")
        if not isinstance(d, dict) or d.get("format") != PLAN_FORMAT:
            raise ConfigError(located(resume, None, "not a generalise run (no readable "
                                      "plan.json)"))
        plan = GeneralisePlan.from_json(d)
        run = Run.reopen(Path(resume), "generalise")
    else:
        plan = make_plan(config, family, seeds, arenas)
        gens = [generate(a) for a in plan.arena_seeds]  # every arena, before the directory
        run = Run.create(config, "generalise", out, family=family, arenas=len(gens),
                         seeds=list(plan.seeds), executor=executor)
        for g in gens:
            atomic_write_text(arena_path(run.path, g.seed), g.yaml())
        atomic_write_json(run.path / "plan.json", plan.to_json())
    cfg = plan.config
    ceiling = load_ceiling(cfg.ceiling.table) if "ceiling" in plan.policies else None
    learned: dict[int, LearnSummary] = {}
    models: dict[int, ModelFile] = {}
    for s in plan.seeds:
        d = _read(_learn_file(run.path, s))
        if isinstance(d, dict) and "model" in d:
            learned[s] = LearnSummary.from_json(d["summary"])
            models[s] = ModelFile.model_validate(d["model"])
    results: dict[tuple[int, str, int], list[EpisodeResult]] = {}
    for key in plan.tasks():
        d = _read(_task_file(run.path, *key))
        if isinstance(d, list):
            results[key] = [EpisodeResult.from_json(e) for e in d]
    n_learn = len(plan.seeds)
    total = len(plan.tasks()) + n_learn
    with run, stop_signals() as got:
        if progress:
            progress(len(results) + len(learned), total,
                     "resumed" if results or learned else "starting")
        try:
            with make_executor(executor, jobs, address) as ex:
                def submit(a, p, s):
                    content = models[s] if p == "learned" else ceiling if p == "ceiling" else None
                    ex.submit(("arena", a, p, s), arena_task, cfg,
                              str(arena_path(run.path, a)), p, s, content)

                for s in plan.seeds:
                    if s not in models:
                        ex.submit(("learn", s), learn_task, cfg, s)
                for a, p, s in plan.tasks():
                    if (a, p, s) not in results and (p != "learned" or s in models):
                        submit(a, p, s)
                for key, res in ex.as_completed():
                    if key[0] == "learn":
                        s = key[1]
                        learned[s], models[s] = res
                        atomic_write_json(_learn_file(run.path, s),
                                          {"summary": res[0].to_json(),
                                           "model": res[1].model_dump(mode="json")})
                        for a in plan.arena_seeds:
                            if (a, "learned", s) not in results:
                                submit(a, "learned", s)
                        what = f"learning seed {s}"
                    else:
                        _, a, p, s = key
                        results[(a, p, s)] = res
                        atomic_write_json(_task_file(run.path, a, p, s),
                                          [e.to_json() for e in res])
                        what = f"arena {a} {p} seed {s}"
                    if progress:
                        progress(len(results) + len(learned), total, what)
        except KeyboardInterrupt:
            run.status = "interrupted"
        summary = write_generalise_report(run.path, plan, results, learned, figures)
        if run.status == "interrupted":
            summary = replace(summary, interrupted=got["signal"] or signal.SIGINT)
    return run.path, summary
