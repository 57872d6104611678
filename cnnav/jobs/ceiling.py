"""``cnnav ceiling``: what one family of modulations of the three reflexes can do in an arena.

The ``ceiling`` policy (:class:`~cnnav.model.policies.CeilingPolicy`) takes its weights k from
a table indexed by the stimuli themselves (:mod:`cnnav.model.ceiling`: bins of the front range
and of the target sensor), with no RD-CNN and no learning. This module finds such a table by
CMA-ES (the ``cma`` library, its normal samples drawn from the run's one generator): every
candidate table drives a protocol's episodes on the search seeds, and its score is their mean
number of actions (an unfinished episode counts its cap, as in the tables). The protocols:

* ``sequences``: Table 2's, P0-P3 from H in the learning arena (what ``cnnav ceiling`` does
  by default, and what compare's ``ceiling`` column is searched on);
* ``headings``: Table 4's, the arena's own sequence from every initial heading (``compare
  --oracle``: the search in a test arena itself, its upper bound there).

The seeds are validation seeds (``ceiling.seed``, default 100): the search never sees a seed
that is reported. At the end the CMA-ES mean and the best candidate scored are scored again
on ``ceiling.select_seeds`` seeds and the better one is the table. What the ceiling is: a
bound on modulations of this family in this arena, found by a noisy search (so a lower bound
on that family's best); what it is not: a bound on every controller (docs/reproduction.md).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cnnav.config import ExperimentConfig
from cnnav.errors import CnnavError
from cnnav.jobs.executor import check_executor, make_executor, stop_signals
from cnnav.jobs.test import EpisodeSpec, run_episode
from cnnav.model.ceiling import context_names, n_contexts
from cnnav.modelfile import CeilingFile, ceiling_digest, ceiling_text
from cnnav.robot.placement import load_placed_arena
from cnnav.runs import Run, atomic_write_json, atomic_write_text

PROTOCOLS = ("sequences", "headings")


@dataclass(frozen=True)
class Protocol:
    """The episodes a table is scored on, per seed: ``(sequence_name, sequence, heading)``
    in ``arena`` (a bundled name or a file), each capped at ``max_actions``."""

    name: str
    arena: str
    episodes: tuple[tuple[str, tuple[int, ...], float | None], ...]
    max_actions: int

    def specs(self, policy: str, seed: int, max_actions: int | None = None
              ) -> list[EpisodeSpec]:
        cap = max_actions or self.max_actions
        return [EpisodeSpec(policy=policy, sequence_name=name, sequence=seq, arena=self.arena,
                            seed=seed, heading_deg=h, max_actions=cap)
                for name, seq, h in self.episodes]


def protocol(config: ExperimentConfig, kind: str = "sequences",
             arena: str | None = None) -> Protocol:
    """Table 2's protocol in ``arena`` (default: the learning arena), or Table 4's
    (``headings``; default arena: ``test.second_arena``)."""
    if kind == "sequences":
        path = arena or config.arena
        eps = tuple((n, ids, None) for n, ids in config.test.sequences.items())
    elif kind == "headings":
        path = arena or config.test.second_arena
        seq = load_placed_arena(path, config.robot.body).default_sequence()
        eps = tuple(("headings", seq, float(h)) for h in config.test.headings_deg)
    else:
        raise CnnavError(f"--protocol: {kind!r}: choose {', '.join(PROTOCOLS)}")
    return Protocol(kind, path, eps, config.test.max_actions)


def score_task(config: ExperimentConfig, proto: Protocol, table: CeilingFile | None,
               seed: int, max_actions: int | None = None) -> list[tuple[int, int, bool]]:
    """(actions, contact events, finished) of every episode of ``proto`` on ``seed`` with the
    ceiling ``table`` (None: the fixed weights, for reference), capped at ``max_actions``
    (default the protocol's)."""
    arena = load_placed_arena(proto.arena, config.robot.body)
    policy = "fixed" if table is None else "ceiling"
    out = []
    for spec in proto.specs(policy, seed, max_actions):
        res, _ = run_episode(config, spec, model=table, arena=arena)
        out.append((res.actions, res.collisions, res.finished))
    return out


def table_of(x: np.ndarray, config: ExperimentConfig, arena: str,
             search: dict | None = None) -> CeilingFile:
    """The ceiling file of a candidate ``x`` (3 weights per context, clipped to [0, 1])."""
    c = config.ceiling
    k = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0).reshape(-1, 3)
    return CeilingFile(arena=str(arena), front_m=c.front_m, phase_deg=c.phase_deg,
                       k=tuple(tuple(float(v) for v in row) for row in k),
                       settings_digest=ceiling_digest(config), search=search)


@dataclass(frozen=True)
class Generation:
    """One CMA-ES generation: scores of its candidates (mean actions), of its mean."""

    index: int
    best: float
    median: float
    sigma: float


@dataclass(frozen=True)
class CeilingResult:
    """What a search found: the table, its selection scores and the fixed weights' on the
    same seeds, the history."""

    table: CeilingFile
    select_score: float
    fixed_score: float
    history: tuple[Generation, ...]
    evaluations: int
    wall_s: float
    #: the signal that ended the search early (None: it ran to the end)
    interrupted: int | None = None


def _scores(ex, config, proto, tables, seeds, progress=None, what="",
            max_actions: int | None = None) -> list[float]:
    """Mean actions of each table (None: fixed) over ``seeds``, computed by ``ex``."""
    totals = [0.0] * len(tables)
    counts = [0] * len(tables)
    for i, t in enumerate(tables):
        for s in seeds:
            ex.submit(i, score_task, config, proto, t, s, max_actions)
    for i, eps in ex.as_completed():
        totals[i] += sum(a for a, _, _ in eps)
        counts[i] += len(eps)
        if progress:
            progress(what)
    return [t / n for t, n in zip(totals, counts, strict=True)]


def search_ceiling(config: ExperimentConfig, proto: Protocol, *, jobs: int | None = None,
                   executor: str = "local", address: str | None = None,
                   progress=None) -> CeilingResult:
    """CMA-ES over ceiling tables on ``proto`` (see the module docstring). ``progress(done,
    total, what)`` after every scored (candidate, seed). SIGINT / SIGTERM end the search
    after the generation in flight is dropped: the best so far is selected and returned
    (``interrupted``)."""
    import cma

    c = config.ceiling
    rng = np.random.default_rng(c.seed)
    n = 3 * n_contexts(c.front_m, c.phase_deg)
    f = config.behaviours.fixed
    x0 = np.tile([f.k_o, f.k_a, f.k_p], n // 3)
    # cma's normal samples from the run's generator (option randn; its seed is then unused)
    es = cma.CMAEvolutionStrategy(x0, c.sigma0, {
        "bounds": [0.0, 1.0], "popsize": c.popsize, "maxiter": c.generations,
        "randn": lambda lam, dim: rng.standard_normal((lam, dim)), "seed": np.nan,
        "verbose": -9, "tolfun": 0.0, "tolflatfitness": 10**9})
    search_seeds = [c.seed + i for i in range(c.search_seeds)]
    select_seeds = [c.seed + i for i in range(c.select_seeds)]
    total = c.generations * c.popsize * len(search_seeds) + 3 * len(select_seeds)
    done = [0]

    def tick(what):
        done[0] += 1
        if progress:
            progress(done[0], total, what)

    history: list[Generation] = []
    best_x, best_f = x0.copy(), float("inf")
    t0 = time.perf_counter()
    interrupted = None
    with make_executor(executor, jobs, address) as ex, stop_signals() as got:
        try:
            for g in range(c.generations):
                xs = es.ask()
                tables = [table_of(x, config, proto.arena) for x in xs]
                fs = _scores(ex, config, proto, tables, search_seeds, tick,
                             f"generation {g + 1}", c.max_actions)
                es.tell(xs, fs)
                i = int(np.argmin(fs))
                if fs[i] < best_f:
                    best_x, best_f = np.asarray(xs[i]).copy(), fs[i]
                history.append(Generation(g + 1, float(min(fs)), float(np.median(fs)),
                                          float(es.sigma)))
        except KeyboardInterrupt:
            interrupted = int(got["signal"] or 2)
            ex.cancel()
    finals = [np.asarray(es.result.xfavorite), best_x]
    if interrupted is None:  # the final choice on the selection seeds: the mean, the best, fixed
        with make_executor(executor, jobs, address) as ex:
            scores = _scores(ex, config, proto,
                             [table_of(x, config, proto.arena) for x in finals] + [None],
                             select_seeds, tick, "selection")
    else:  # stopped: the best scored so far, on the search seeds only
        scores = [float("inf"), best_f, float("nan")]
    pick = int(np.argmin(scores[:2]))
    wall = time.perf_counter() - t0
    record = {
        "method": "CMA-ES (cma)", "protocol": proto.name, "arena": proto.arena,
        "search_seeds": search_seeds, "select_seeds": select_seeds,
        "generations": len(history), "popsize": c.popsize, "sigma0": c.sigma0,
        "search_max_actions": c.max_actions, "select_max_actions": proto.max_actions,
        "evaluations": len(history) * c.popsize * len(search_seeds),
        "picked": ("cma mean", "best scored")[pick],
        "select_score_mean_actions": scores[pick],
        "fixed_select_score_mean_actions": scores[2] if np.isfinite(scores[2]) else None,
        "interrupted": interrupted is not None,
    }
    table = table_of(finals[pick], config, proto.arena, record)
    return CeilingResult(table, scores[pick], scores[2], tuple(history),
                         record["evaluations"], wall, interrupted)


def ceiling_markdown(result: CeilingResult) -> str:
    """The table (a row per context) and the search's figures, as Markdown."""
    t = result.table
    names = context_names(t.front_m, t.phase_deg)
    lines = [f"# Ceiling table ({t.search['protocol']} protocol, {t.search['arena']})", "",
             (f"Interrupted: the best table so far, {result.select_score:.1f} mean actions "
              "on the search seeds." if result.interrupted else
              f"Mean actions on the selection seeds {t.search['select_seeds'][0]}-"
              f"{t.search['select_seeds'][-1]}: ceiling {result.select_score:.1f}, fixed "
              f"{result.fixed_score:.1f}") + f" ({result.evaluations} evaluations, "
             f"{result.wall_s:.0f} s).", "",
             "| context | k_o | k_a | k_p |", "|---|---|---|---|"]
    lines += [f"| {n} | {k[0]:.2f} | {k[1]:.2f} | {k[2]:.2f} |"
              for n, k in zip(names, t.k, strict=True)]
    lines += ["", "| generation | best | median | sigma |", "|---|---|---|---|"]
    lines += [f"| {g.index} | {g.best:.1f} | {g.median:.1f} | {g.sigma:.3f} |"
              for g in result.history]
    return "\n".join(lines) + "\n"


def write_ceiling(folder: Path, result: CeilingResult, figures: bool = True) -> None:
    """A search's files in ``folder``: ceiling.json, ceiling.md, search.json, search.png."""
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_text(folder / "ceiling.json", ceiling_text(result.table))
    atomic_write_text(folder / "ceiling.md", ceiling_markdown(result))
    atomic_write_json(folder / "search.json", {
        "select_score": result.select_score,
        "fixed_score": result.fixed_score if np.isfinite(result.fixed_score) else None,
        "evaluations": result.evaluations, "wall_s": result.wall_s,
        "history": [g.__dict__ for g in result.history]})
    if figures and result.history:
        from cnnav.draw.ceiling import plot_search

        plot_search(result, folder / "search.png")


def run_ceiling(config: ExperimentConfig, *, kind: str = "sequences", arena: str | None = None,
                out: Path | None = None, jobs: int | None = None, executor: str = "local",
                address: str | None = None, figures: bool = True,
                progress=None) -> tuple[Path, CeilingResult]:
    """Search a ceiling table into a fresh run directory: ``ceiling.json`` (a ceiling file:
    ``cnnav test --policy ceiling --model RUN/ceiling.json``, ``--set ceiling.table=...``),
    ``ceiling.md``, ``search.json`` and ``search.png``."""
    check_executor(executor, jobs, address)
    proto = protocol(config, kind, arena)
    with Run.create(config, "ceiling", out, protocol=kind, arena=proto.arena) as run:
        result = search_ceiling(config, proto, jobs=jobs, executor=executor, address=address,
                                progress=progress)
        write_ceiling(run.path, result, figures)
        if result.interrupted:
            run.status = "interrupted"
    return run.path, result
