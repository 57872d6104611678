"""Tables 2-4 and the comparison figures from a list of episodes (``cnnav compare``).

:func:`sequence_table` and :func:`table4` compute the tables from
:class:`~cnnav.jobs.test.EpisodeResult` lists (the arithmetic is :mod:`cnnav.evaluation`'s);
the ``*_markdown`` / ``*_csv`` functions format them; :func:`write_report` writes them, the
episodes, the figures and summary.json.
"""

from __future__ import annotations

import csv
import io
import signal
from dataclasses import asdict, dataclass
from pathlib import Path

from cnnav.config import ExperimentConfig
from cnnav.evaluation import (
    PAPER_TABLE2,
    PAPER_TABLE3,
    PAPER_TABLE4,
    POLICY_ORDER,
    improvement,
    stat,
)
from cnnav.jobs.learn import LearnSummary
from cnnav.jobs.test import EpisodeResult
from cnnav.recording.trajectory import TrajectoryRecorder
from cnnav.robot.placement import load_placed_arena
from cnnav.runs import atomic_write_json, atomic_write_text

METRICS = {"table2": ("actions", PAPER_TABLE2), "table3": ("collisions", PAPER_TABLE3)}
TABLE4_POLICIES = ("fixed", "learned")
#: Table 4's rows: its name of the metric, the episode's
TABLE4_METRICS = (("steps", "actions"), ("collisions", "collisions"))


@dataclass(frozen=True)
class SequenceCell:
    """One policy on one sequence over the seeds: the stats of ``values`` (one per seed),
    how many runs were unfinished and the improvement over the row's worst policy [%]."""

    mean: float
    std: float
    ci95: float
    n: int
    unfinished: int
    values: tuple[int, ...]
    improvement: float

    def text(self) -> str:
        """The Markdown cell: mean ± CI (mean alone for one run), unfinished runs."""
        text = f"{self.mean:.1f}" if self.n <= 1 else f"{self.mean:.1f} ± {self.ci95:.1f}"
        return text + (f" ({self.unfinished}/{self.n} unfinished)" if self.unfinished else "")

    def to_json(self) -> dict:
        return asdict(self) | {"values": list(self.values)}


@dataclass(frozen=True)
class SequenceRow:
    """A sequence's row of Table 2 or 3: ours per policy (the policies that ran), the paper's
    values and improvements (None for a sequence the paper has not)."""

    ours: dict[str, SequenceCell]
    paper: dict[str, int] | None
    paper_improvement: dict[str, float] | None

    def to_json(self) -> dict:
        return {"ours": {p: c.to_json() for p, c in self.ours.items()}, "paper": self.paper,
                "paper_improvement": self.paper_improvement}


@dataclass(frozen=True)
class Table4Cell:
    """A policy's Table 4 cell: mean and std over every run (seeds x headings), unfinished
    runs, the 95 % CI of the per-seed means and the number of seeds."""

    mean: float
    std: float
    n: int
    unfinished: int
    seed_means_ci95: float
    seeds: int

    def text(self) -> str:
        unf = f" ({self.unfinished}/{self.n} unfinished)" if self.unfinished else ""
        return f"{self.mean:.1f} ± {self.std:.1f}{unf}"

    def to_json(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Table4Row:
    """A Table 4 row (steps or collisions): ours per policy, the paper's (mean, std)."""

    ours: dict[str, Table4Cell]
    paper: dict[str, tuple[float, float]]

    def to_json(self) -> dict:
        return {"ours": {p: c.to_json() for p, c in self.ours.items()},
                "paper": {p: {"mean": m, "std": sd} for p, (m, sd) in self.paper.items()}}


@dataclass(frozen=True)
class Tables:
    """Tables 2 and 3 (rows by sequence) and Table 4 (rows ``steps``, ``collisions``)."""

    table2: dict[str, SequenceRow]
    table3: dict[str, SequenceRow]
    table4: dict[str, Table4Row]

    def to_json(self) -> dict:
        return {"table2": {k: r.to_json() for k, r in self.table2.items()},
                "table3": {k: r.to_json() for k, r in self.table3.items()},
                "table4": {k: r.to_json() for k, r in self.table4.items()}}


@dataclass(frozen=True)
class LearnedSeed:
    """A seed's learning run in a compare: its model file and summary."""

    model: str
    summary: LearnSummary


@dataclass(frozen=True)
class CompareSummary:
    """summary.json of a compare run. ``interrupted``: the signal that stopped the run early
    (None: it ran to the end); not written (the manifest says)."""

    seeds: list[int]
    model: str | None
    episodes: int
    learning: dict[int, LearnedSeed]
    tables: Tables
    figures: list[str]
    panels: list[str]
    interrupted: signal.Signals | None = None

    def to_json(self) -> dict:
        return {
            "seeds": self.seeds,
            "model": self.model,
            "episodes": self.episodes,
            "learning": {str(s): self.learning[s].summary.to_json()
                         | {"model": self.learning[s].model} for s in sorted(self.learning)},
            "tables": self.tables.to_json(),
            "figures": self.figures,
            "panels": self.panels,
        }


def _of(episodes: list[EpisodeResult], sequence: str, policy: str) -> list[EpisodeResult]:
    return [e for e in episodes if e.spec.sequence_name == sequence and e.spec.policy == policy]


def sequence_table(episodes: list[EpisodeResult], sequences, metric: str,
                   paper: dict) -> dict[str, SequenceRow]:
    """Per sequence and policy: stats over seeds of the episodes' ``metric`` (``actions`` or
    ``collisions``), unfinished runs, improvement (from means). Sequences and policies
    without episodes are left out."""
    rows = {}
    for seq in sequences:
        found = {}
        for pol in POLICY_ORDER:
            eps = _of(episodes, seq, pol)
            if eps:
                found[pol] = eps
        if not found:
            continue
        stats = {p: stat(getattr(e, metric) for e in eps) for p, eps in found.items()}
        imp = improvement({p: s.mean for p, s in stats.items()})
        cells = {p: SequenceCell(mean=s.mean, std=s.std, ci95=s.ci95, n=s.n,
                                 unfinished=sum(not e.finished for e in found[p]),
                                 values=tuple(getattr(e, metric) for e in found[p]),
                                 improvement=imp[p])
                 for p, s in stats.items()}
        ref = paper.get(seq)
        rows[seq] = SequenceRow(ours=cells, paper=ref,
                                paper_improvement=improvement(ref) if ref else None)
    return rows


def table4(episodes: list[EpisodeResult]) -> dict[str, Table4Row]:
    """Second arena, initial headings: mean and std per policy over every run (and the 95 %
    CI of the per-seed means)."""
    out = {}
    for key, metric in TABLE4_METRICS:
        row = {}
        for pol in TABLE4_POLICIES:
            eps = _of(episodes, "table4", pol)
            if not eps:
                continue
            seeds = sorted({e.spec.seed for e in eps})
            per_seed = [stat(getattr(e, metric) for e in eps if e.spec.seed == s).mean
                        for s in seeds]
            s = stat(getattr(e, metric) for e in eps)
            row[pol] = Table4Cell(mean=s.mean, std=s.std, n=s.n,
                                  unfinished=sum(not e.finished for e in eps),
                                  seed_means_ci95=stat(per_seed).ci95, seeds=len(seeds))
        out[key] = Table4Row(ours=row, paper=dict(PAPER_TABLE4[key]))
    return out


def compare_tables(episodes: list[EpisodeResult], sequences) -> Tables:
    """Tables 2-4 of ``episodes`` (Tables 2-3 on ``sequences``)."""
    return Tables(table2=sequence_table(episodes, sequences, *METRICS["table2"]),
                  table3=sequence_table(episodes, sequences, *METRICS["table3"]),
                  table4=table4(episodes))


def sequence_markdown(title: str, rows: dict[str, SequenceRow]) -> str:
    head = ("| Sequence | Random | Fixed | Learned | Impr. random % | Impr. fixed % | "
            "Impr. learned % | Paper R / F / L | Paper impr. % R / F / L |")
    lines = [f"### {title}", "", head, "|" + "---|" * 9]
    for seq, r in rows.items():
        o = r.ours
        vals = [o[p].text() if p in o else "–" for p in POLICY_ORDER]
        imps = [f"{o[p].improvement:.1f}" if p in o else "–" for p in POLICY_ORDER]
        if r.paper:
            pv = " / ".join(str(r.paper[p]) for p in POLICY_ORDER)
            pi = " / ".join(f"{r.paper_improvement[p]:.1f}" for p in POLICY_ORDER)
        else:
            pv = pi = "–"
        lines.append(f"| {seq} | " + " | ".join(vals + imps + [pv, pi]) + " |")
    return "\n".join(lines) + "\n"


def sequence_csv(rows: dict[str, SequenceRow]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["sequence", "policy", "mean", "std", "ci95", "n", "unfinished", "improvement",
                "paper", "paper_improvement"])
    for seq, r in rows.items():
        for p, c in r.ours.items():
            w.writerow([seq, p, f"{c.mean:.4g}", f"{c.std:.4g}", f"{c.ci95:.4g}", c.n,
                        c.unfinished, f"{c.improvement:.4g}",
                        r.paper[p] if r.paper else "",
                        f"{r.paper_improvement[p]:.4g}" if r.paper else ""])
    return buf.getvalue()


def table4_markdown(t4: dict[str, Table4Row]) -> str:
    lines = ["### Table 4: second arena, initial headings (mean ± std over runs)", "",
             "| | Fixed | Learned | Paper fixed | Paper learned |", "|---|---|---|---|---|"]
    for key, r in t4.items():
        cells = []
        for p in TABLE4_POLICIES:
            c = r.ours.get(p)
            cells.append("–" if c is None else c.text())
        cells += [f"{r.paper[p][0]:g} ± {r.paper[p][1]:g}" for p in TABLE4_POLICIES]
        lines.append(f"| number of {key} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def table4_csv(t4: dict[str, Table4Row]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["metric", "policy", "mean", "std", "n", "unfinished", "seed_means_ci95",
                "paper_mean", "paper_std"])
    for key, r in t4.items():
        for p, c in r.ours.items():
            w.writerow([key, p, f"{c.mean:.4g}", f"{c.std:.4g}", c.n, c.unfinished,
                        f"{c.seed_means_ci95:.4g}", r.paper[p][0], r.paper[p][1]])
    return buf.getvalue()


TITLES = {"table2": "Table 2: actions to retrieve all targets (mean ± 95 % CI over seeds)",
          "table3": "Table 3: collisions (mean ± 95 % CI over seeds)"}


def episode_order(e: EpisodeResult):
    """How episodes.json lists the episodes: by seed, policy, sequence, heading."""
    return (e.spec.seed, e.spec.policy, e.spec.sequence_name, e.spec.heading_deg or 0.0)


def write_report(out: Path, config: ExperimentConfig, episodes: list[EpisodeResult],
                 trajectories: dict[tuple[str, str], TrajectoryRecorder],
                 learned: dict[int, LearnedSeed], seeds: list[int],
                 model: str | None, figures: bool = True) -> CompareSummary:
    """Write tables (md, csv, json), episodes.json, figures (unless not ``figures``) and
    summary.json. ``trajectories``: by (policy, sequence), the first seed's, for the
    Figs. 8-9 panels."""
    from cnnav.draw.compare import plot_metric, plot_table4

    episodes = sorted(episodes, key=episode_order)
    atomic_write_json(out / "episodes.json", [e.to_json() for e in episodes])
    tables = compare_tables(episodes, list(config.test.sequences))
    md = []
    for name, (metric, _) in METRICS.items():
        rows = getattr(tables, name)
        text = sequence_markdown(TITLES[name], rows)
        md.append(text)
        atomic_write_text(out / f"{name}.md", text)
        atomic_write_text(out / f"{name}.csv", sequence_csv(rows))
        atomic_write_json(out / f"{name}.json", {k: r.to_json() for k, r in rows.items()})
        if rows and figures:
            plot_metric(rows, metric, out / f"{metric}.png", len(seeds))
    t4 = tables.table4
    text = table4_markdown(t4)
    md.append(text)
    atomic_write_text(out / "table4.md", text)
    atomic_write_text(out / "table4.csv", table4_csv(t4))
    atomic_write_json(out / "table4.json", {k: r.to_json() for k, r in t4.items()})
    if figures and any(r.ours for r in t4.values()):
        plot_table4(episodes, out / "table4.png")
    atomic_write_text(out / "tables.md", "\n".join(md))
    panels = _panels(out, config, episodes, trajectories) if figures else []
    summary = CompareSummary(seeds=seeds, model=model, episodes=len(episodes), learning=learned,
                             tables=tables, figures=sorted(p.name for p in out.glob("*.png")),
                             panels=panels)
    atomic_write_json(out / "summary.json", summary.to_json())
    return summary


def _panels(out, config, episodes: list[EpisodeResult], trajectories) -> list[str]:
    from cnnav.draw.trajectory import plot_panel

    made = []
    for seq, arena_path, name, title in (
        ("P0", config.arena, "fig8_P0.png", "Fig. 8: sequence P0, first seed"),
        ("table4", config.test.second_arena, "fig9_second_arena.png",
         "Fig. 9: second arena, first heading, first seed"),
    ):
        items = []
        for pol in POLICY_ORDER:
            t = trajectories.get((pol, seq))
            if t is None:
                continue
            first = min(x.spec.seed for x in episodes)
            res = next(e for e in _of(episodes, seq, pol) if e.spec.seed == first)
            items.append((res, t))
        if items:
            arena = load_placed_arena(arena_path, config.robot.body)
            plot_panel(arena, items, out / name, title)
            made.append(name)
    return made
