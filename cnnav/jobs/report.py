"""Tables 2-5 and the comparison figures from a list of episodes (``cnnav compare``).

:func:`sequence_table` (Tables 2-3) and :func:`heading_table` (Table 4, and Table 5: the same
protocol in the third arena, :data:`HEADING_TABLES`) compute the tables from
:class:`~cnnav.jobs.test.EpisodeResult` lists (the arithmetic is :mod:`cnnav.evaluation`'s);
the ``*_markdown`` / ``*_csv`` functions format them; :func:`write_report` writes them, the
episodes, the figures and summary.json.

Collisions are contact events (an action in which a contact began, the paper's count);
Table 3 and the heading tables also show the actions in contact (docs/collisions.md).
"""

from __future__ import annotations

import csv
import io
import math
import signal
from dataclasses import asdict, dataclass, field
from pathlib import Path

from cnnav.config import ExperimentConfig
from cnnav.evaluation import (
    COMPARED_ORDER,
    HEADING_ORDER,
    LABELS,
    PAPER_TABLE2,
    PAPER_TABLE3,
    PAPER_TABLE4,
    POLICY_ORDER,
    GainShare,
    gain_share,
    improvement,
    stat,
)
from cnnav.jobs.learn import LearnSummary
from cnnav.jobs.test import EpisodeResult
from cnnav.recording.trajectory import TrajectoryRecorder
from cnnav.robot.placement import load_placed_arena
from cnnav.runs import atomic_write_json, atomic_write_text

METRICS = {"table2": ("actions", PAPER_TABLE2), "table3": ("collisions", PAPER_TABLE3)}
#: the episode metric shown beside a sequence table's own (Table 3: actions in contact)
SECONDARY = {"table3": "contact_actions"}
#: the paper's policies of Table 4
TABLE4_POLICIES = ("fixed", "learned")
def columns(rows) -> tuple[str, ...]:
    """The policy columns of a Table 2-3: the paper's three, then each bound and baseline
    with a cell."""
    return POLICY_ORDER + tuple(b for b in COMPARED_ORDER if b not in POLICY_ORDER
                                and any(b in r.ours for r in rows.values()))


def heading_columns(rows) -> tuple[str, ...]:
    """The policy columns of a heading table: fixed and learned, then each bound and
    baseline with a cell."""
    return TABLE4_POLICIES + tuple(b for b in HEADING_ORDER if b not in TABLE4_POLICIES
                                   and any(b in r.ours for r in rows.values()))
#: the heading tables' rows: the table's key of the metric, the episode's, the row's label
TABLE4_METRICS = (("steps", "actions", "number of steps"),
                  ("collisions", "collisions", "number of collisions (contact events)"),
                  ("contact_actions", "contact_actions", "number of actions in contact"))


@dataclass(frozen=True)
class HeadingTable:
    """A table of Table 4's protocol (fixed and learned from ``test.headings_deg`` in an
    arena the robot never learned in): ``name`` is the table's and its episodes'
    ``sequence_name``; ``arena_key`` the :class:`~cnnav.config.TestPhaseConfig` field of its
    arena (None there: no such table); ``paper``: the paper's (mean, std) per metric and
    policy (None: the paper has no such table); ``panel``, ``panel_title``: the trajectory
    figure of the first heading and seed."""

    name: str
    arena_key: str
    title: str
    paper: dict[str, dict[str, tuple[float, float]]] | None
    panel: str
    panel_title: str


HEADING_TABLES = (
    HeadingTable("table4", "second_arena", "Table 4: second arena, initial headings",
                 PAPER_TABLE4, "fig9_second_arena.png",
                 "Fig. 9: second arena, first heading, first seed"),
    HeadingTable("table5", "third_arena", "Table 5: generalisation, the third arena, initial "
                 "headings", None, "third_arena.png", "Third arena: first heading, first seed"),
)


def heading_tables(config: ExperimentConfig) -> list[tuple[HeadingTable, str]]:
    """The heading tables that ``config`` asks for, each with its arena (a bundled name or a
    file); a table whose arena is null is left out."""
    out = []
    for t in HEADING_TABLES:
        arena = getattr(config.test, t.arena_key)
        if arena is not None:
            out.append((t, arena))
    return out


def number(value: float | None, fmt: str = ".4g") -> str:
    """A CSV cell: ``value`` in ``fmt``, blank when undefined (None: the CI of one seed;
    NaN: the mean of no value)."""
    return "" if value is None or not math.isfinite(value) else format(value, fmt)


@dataclass(frozen=True)
class SequenceCell:
    """One policy on one sequence over the seeds: the stats of ``values`` (one per seed),
    how many runs were unfinished and the improvement over the row's worst policy [%].
    ``std`` and ``ci95`` are None (undefined) for one seed."""

    mean: float
    std: float | None
    ci95: float | None
    n: int
    unfinished: int
    values: tuple[int, ...]
    improvement: float

    def text(self, unfinished: bool = True) -> str:
        """The Markdown cell: mean ± CI (mean alone for one run), unfinished runs (unless not
        ``unfinished``)."""
        text = (f"{self.mean:.1f}" if self.n <= 1 or self.ci95 is None
                else f"{self.mean:.1f} ± {self.ci95:.1f}")
        unf = f" ({self.unfinished}/{self.n} unfinished)" if self.unfinished and unfinished else ""
        return text + unf

    def to_json(self) -> dict:
        return asdict(self) | {"values": list(self.values)}


@dataclass(frozen=True)
class SequenceRow:
    """A sequence's row of Table 2 or 3: ours per policy (the policies that ran), the paper's
    values and improvements (None for a sequence the paper has not)."""

    ours: dict[str, SequenceCell]
    paper: dict[str, int] | None
    paper_improvement: dict[str, float] | None
    #: Table 3: the actions in contact per policy (beside the contact events); else None
    contact_actions: dict[str, SequenceCell] | None = None

    def to_json(self) -> dict:
        out = {"ours": {p: c.to_json() for p, c in self.ours.items()}, "paper": self.paper,
               "paper_improvement": self.paper_improvement}
        if self.contact_actions is not None:
            out["contact_actions"] = {p: c.to_json() for p, c in self.contact_actions.items()}
        return out


@dataclass(frozen=True)
class Table4Cell:
    """A policy's Table 4 cell: mean and std over every run (seeds x headings), unfinished
    runs, the 95 % CI of the per-seed means and the number of seeds (``std`` None for one
    run, ``seed_means_ci95`` None for one seed: undefined)."""

    mean: float
    std: float | None
    n: int
    unfinished: int
    seed_means_ci95: float | None
    seeds: int

    def text(self, unfinished: bool = True) -> str:
        """The Markdown cell: mean ± std (mean alone for one run), unfinished runs (unless not
        ``unfinished``)."""
        unf = f" ({self.unfinished}/{self.n} unfinished)" if self.unfinished and unfinished else ""
        std = "" if self.n <= 1 or self.std is None else f" ± {self.std:.1f}"
        return f"{self.mean:.1f}{std}{unf}"

    def to_json(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Table4Row:
    """A heading table's row (steps, collisions or actions in contact): ours per policy, the
    paper's (mean, std) per policy (None: the paper has none)."""

    ours: dict[str, Table4Cell]
    paper: dict[str, tuple[float, float]] | None

    def to_json(self) -> dict:
        paper = None if self.paper is None else {
            p: {"mean": m, "std": sd} for p, (m, sd) in self.paper.items()}
        return {"ours": {p: c.to_json() for p, c in self.ours.items()}, "paper": paper}


@dataclass(frozen=True)
class Tables:
    """Tables 2 and 3 (rows by sequence), Table 4 and Table 5 (rows ``steps``,
    ``collisions``, ``contact_actions``; Table 5 None without a third arena)."""

    table2: dict[str, SequenceRow]
    table3: dict[str, SequenceRow]
    table4: dict[str, Table4Row]
    table5: dict[str, Table4Row] | None = None

    def to_json(self) -> dict:
        out = {"table2": {k: r.to_json() for k, r in self.table2.items()},
               "table3": {k: r.to_json() for k, r in self.table3.items()},
               "table4": {k: r.to_json() for k, r in self.table4.items()}}
        if self.table5 is not None:
            out["table5"] = {k: r.to_json() for k, r in self.table5.items()}
        return out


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
    #: per baseline (``--baselines``) and seed, its training run's summary (budget, actions,
    #: training wall time, ...)
    baselines: dict[str, dict[int, dict]] = field(default_factory=dict)
    #: the learned policy's share of each bound's gain (:func:`gain_shares`)
    shares: dict[str, dict[str, dict[str, GainShare]]] = field(default_factory=dict)
    #: warnings about the run (e.g. a ceiling table searched with other settings)
    notes: list[str] = field(default_factory=list)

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
            "baselines": {b: {str(s): v[s] for s in sorted(v)} for b, v in self.baselines.items()},
            "shares": {t: {r: {b: g.as_dict() for b, g in by.items()} for r, by in rows.items()}
                       for t, rows in self.shares.items()},
            "notes": self.notes,
        }


def _of(episodes: list[EpisodeResult], sequence: str, policy: str) -> list[EpisodeResult]:
    return [e for e in episodes if e.spec.sequence_name == sequence and e.spec.policy == policy]


def _sequence_cells(found: dict[str, list[EpisodeResult]], metric: str
                    ) -> dict[str, SequenceCell]:
    """Per policy: stats over seeds of the episodes' ``metric``, unfinished runs and the
    improvement (from means)."""
    stats = {p: stat(getattr(e, metric) for e in eps) for p, eps in found.items()}
    imp = improvement({p: s.mean for p, s in stats.items()}, POLICY_ORDER)
    return {p: SequenceCell(mean=s.mean, std=s.std, ci95=s.ci95, n=s.n,
                            unfinished=sum(not e.finished for e in found[p]),
                            values=tuple(getattr(e, metric) for e in found[p]),
                            improvement=imp[p])
            for p, s in stats.items()}


def sequence_table(episodes: list[EpisodeResult], sequences, metric: str,
                   paper: dict, secondary: str | None = None) -> dict[str, SequenceRow]:
    """Per sequence and policy: stats over seeds of the episodes' ``metric`` (``actions`` or
    ``collisions``: contact events), unfinished runs, improvement (from means); with
    ``secondary`` (``contact_actions``) that metric's too, in the rows' ``contact_actions``.
    Sequences and policies without episodes are left out."""
    rows = {}
    for seq in sequences:
        found = {}
        for pol in COMPARED_ORDER:
            eps = _of(episodes, seq, pol)
            if eps:
                found[pol] = eps
        if not found:
            continue
        ref = paper.get(seq)
        rows[seq] = SequenceRow(
            ours=_sequence_cells(found, metric), paper=ref,
            paper_improvement=improvement(ref) if ref else None,
            contact_actions=_sequence_cells(found, secondary) if secondary else None)
    return rows


def heading_table(episodes: list[EpisodeResult], table: HeadingTable = HEADING_TABLES[0]
                  ) -> dict[str, Table4Row]:
    """A heading table (default Table 4: the second arena) of the episodes named
    ``table.name``: per metric (steps, collisions = contact events, actions in contact),
    mean and std per policy over every run (seeds x headings) and the 95 % CI of the
    per-seed means."""
    out = {}
    for key, metric, _ in TABLE4_METRICS:
        row = {}
        for pol in HEADING_ORDER:
            eps = _of(episodes, table.name, pol)
            if not eps:
                continue
            seeds = sorted({e.spec.seed for e in eps})
            per_seed = [stat(getattr(e, metric) for e in eps if e.spec.seed == s).mean
                        for s in seeds]
            s = stat(getattr(e, metric) for e in eps)
            row[pol] = Table4Cell(mean=s.mean, std=s.std, n=s.n,
                                  unfinished=sum(not e.finished for e in eps),
                                  seed_means_ci95=stat(per_seed).ci95, seeds=len(seeds))
        paper = table.paper.get(key) if table.paper is not None else None
        out[key] = Table4Row(ours=row, paper=dict(paper) if paper is not None else None)
    return out


def compare_tables(episodes: list[EpisodeResult], sequences, table5: bool = True) -> Tables:
    """Tables 2-5 of ``episodes`` (Tables 2-3 on ``sequences``; Table 5 None if not
    ``table5``)."""
    return Tables(table2=sequence_table(episodes, sequences, *METRICS["table2"]),
                  table3=sequence_table(episodes, sequences, *METRICS["table3"],
                                        secondary=SECONDARY["table3"]),
                  table4=heading_table(episodes, HEADING_TABLES[0]),
                  table5=heading_table(episodes, HEADING_TABLES[1]) if table5 else None)


def sequence_markdown(title: str, rows: dict[str, SequenceRow]) -> str:
    """Table 2 or 3 in Markdown; rows with ``contact_actions`` (Table 3) get a last column of
    the actions in contact per policy."""
    contact = any(r.contact_actions is not None for r in rows.values())
    pols = columns(rows)
    short = "/".join(p[0].upper() if p in POLICY_ORDER else p.upper() for p in pols)
    head = ("| Sequence | " + " | ".join(LABELS[p] for p in pols) + " | "
            + " | ".join(f"Impr. {p} %" for p in pols)
            + " | Paper R / F / L | Paper impr. % R / F / L |")
    head += f" Actions in contact {short.replace('/', ' / ')} |" if contact else ""
    lines = [f"### {title}", "", head, "|" + "---|" * (2 * len(pols) + 3 + contact)]
    for seq, r in rows.items():
        o = r.ours
        vals = [o[p].text() if p in o else "–" for p in pols]
        imps = [f"{o[p].improvement:.1f}" if p in o else "–" for p in pols]
        if r.paper:
            pv = " / ".join(str(r.paper[p]) for p in POLICY_ORDER)
            pi = " / ".join(f"{r.paper_improvement[p]:.1f}" for p in POLICY_ORDER)
        else:
            pv = pi = "–"
        extra = []
        if contact:
            ca = r.contact_actions or {}
            extra = [" / ".join(ca[p].text(unfinished=False) if p in ca else "–"
                                for p in pols)]
        lines.append(f"| {seq} | " + " | ".join(vals + imps + [pv, pi] + extra) + " |")
    return "\n".join(lines) + "\n"


def sequence_csv(rows: dict[str, SequenceRow]) -> str:
    """Table 2 or 3 as CSV; with ``contact_actions`` (Table 3) two more columns, their mean
    and 95 % CI."""
    contact = any(r.contact_actions is not None for r in rows.values())
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["sequence", "policy", "mean", "std", "ci95", "n", "unfinished", "improvement",
                "paper", "paper_improvement"]
               + (["contact_actions_mean", "contact_actions_ci95"] if contact else []))
    for seq, r in rows.items():
        for p, c in r.ours.items():
            extra = []
            if contact:
                ca = (r.contact_actions or {}).get(p)
                extra = [number(ca.mean), number(ca.ci95)] if ca else ["", ""]
            w.writerow([seq, p, number(c.mean), number(c.std), number(c.ci95), c.n,
                        c.unfinished, f"{c.improvement:.4g}",
                        r.paper[p] if r.paper and p in r.paper else "",
                        f"{r.paper_improvement[p]:.4g}" if r.paper and p in r.paper else ""]
                       + extra)
    return buf.getvalue()


def paper_text(r: Table4Row, policy: str) -> str:
    """The paper's cell of a heading table's row: ``mean ± std``, or – (none)."""
    return "–" if r.paper is None else f"{r.paper[policy][0]:g} ± {r.paper[policy][1]:g}"


def heading_markdown(rows: dict[str, Table4Row], table: HeadingTable = HEADING_TABLES[0]
                     ) -> str:
    """A heading table (default Table 4) in Markdown."""
    labels = {key: label for key, _, label in TABLE4_METRICS}
    pols = heading_columns(rows)
    lines = [f"### {table.title} (mean ± std over runs)", "",
             "| | " + " | ".join(LABELS[p] for p in pols) + " | Paper fixed | Paper learned |",
             "|---|" + "---|" * (len(pols) + 2)]
    for key, r in rows.items():
        cells = []
        for p in pols:
            c = r.ours.get(p)
            cells.append("–" if c is None else c.text())
        cells += [paper_text(r, p) for p in TABLE4_POLICIES]
        lines.append(f"| {labels[key]} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def heading_csv(rows: dict[str, Table4Row]) -> str:
    """A heading table as CSV (paper columns empty where the paper has none)."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["metric", "policy", "mean", "std", "n", "unfinished", "seed_means_ci95",
                "paper_mean", "paper_std"])
    for key, r in rows.items():
        for p, c in r.ours.items():
            paper = r.paper[p] if r.paper is not None and p in r.paper else ("", "")
            w.writerow([key, p, number(c.mean), number(c.std), c.n, c.unfinished,
                        number(c.seed_means_ci95), *paper])
    return buf.getvalue()


def _per_seed(episodes: list[EpisodeResult], sequences, policy: str, metric: str
              ) -> dict[int, float]:
    """Per seed: the mean of ``metric`` over the episodes of ``policy`` on ``sequences``
    (one episode per sequence in Tables 2-3, one per heading in Tables 4-5)."""
    by: dict[int, list[float]] = {}
    for e in episodes:
        if e.spec.policy == policy and e.spec.sequence_name in sequences:
            by.setdefault(e.spec.seed, []).append(getattr(e, metric))
    return {s: sum(v) / len(v) for s, v in by.items()}


def gain_shares(episodes: list[EpisodeResult], config: ExperimentConfig
                ) -> dict[str, dict[str, dict[str, GainShare]]]:
    """The learned policy's share of each bound's gain over the fixed weights,
    (F - L) / (F - C) (:func:`~cnnav.evaluation.gain_share`), on the seeds where all three
    ran: Tables 2 (actions) and 3 (contact events) per sequence and over all of them, the
    heading tables' steps and contact events. {table: {row: {bound: share}}}; empty without
    a bound's episodes."""
    seqs = list(config.test.sequences)
    rows: dict[str, list[tuple[str, list[str], str]]] = {
        "table2": [(q, [q], "actions") for q in seqs] + [("P0-P3", seqs, "actions")],
        "table3": [(q, [q], "collisions") for q in seqs] + [("P0-P3", seqs, "collisions")],
    }
    for t, _ in heading_tables(config):
        rows[t.name] = [("steps", [t.name], "actions"), ("collisions", [t.name], "collisions")]
    out: dict[str, dict[str, dict[str, GainShare]]] = {}
    for table, items in rows.items():
        for row, names, metric in items:
            f = _per_seed(episodes, names, "fixed", metric)
            learned = _per_seed(episodes, names, "learned", metric)
            for bound in ("ceiling", "oracle"):
                b = _per_seed(episodes, names, bound, metric)
                common = sorted(set(f) & set(learned) & set(b))
                if not common:
                    continue
                out.setdefault(table, {}).setdefault(row, {})[bound] = gain_share(
                    [f[s] for s in common], [learned[s] for s in common],
                    [b[s] for s in common])
    return out


def shares_markdown(shares: dict[str, dict[str, dict[str, GainShare]]]) -> str:
    """The gain shares as Markdown: a row per table and row, a column per bound."""
    bounds = [b for b in ("ceiling", "oracle")
              if any(b in r for t in shares.values() for r in t.values())]
    lines = ["### Learned's share of the achievable gain, (F − L) / (F − C), 95 % bootstrap "
             "interval over seeds", "",
             "1: learned as good as the bound; 0: as fixed; < 0: worse than fixed.", "",
             "| Table | Row | " + " | ".join(f"vs {LABELS[b].lower()}" for b in bounds) + " |",
             "|---|---|" + "---|" * len(bounds)]
    for table, rows in shares.items():
        for row, by in rows.items():
            cells = [by[b].text() if b in by else "–" for b in bounds]
            lines.append(f"| {table} | {row} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


TITLES = {"table2": "Table 2: actions to retrieve all targets (mean ± 95 % CI over seeds)",
          "table3": "Table 3: collisions, i.e. contact events (mean ± 95 % CI over seeds)"}


def episode_order(e: EpisodeResult):
    """How episodes.json lists the episodes: by seed, policy, sequence, heading."""
    return (e.spec.seed, e.spec.policy, e.spec.sequence_name, e.spec.heading_deg or 0.0)


def write_report(out: Path, config: ExperimentConfig, episodes: list[EpisodeResult],
                 trajectories: dict[tuple[str, str], TrajectoryRecorder],
                 learned: dict[int, LearnedSeed], seeds: list[int],
                 model: str | None, figures: bool = True,
                 baselines: dict[str, dict[int, dict]] | None = None,
                 notes=(), curves: dict | None = None) -> CompareSummary:
    """Write tables (md, csv, json), episodes.json, figures (unless not ``figures``) and
    summary.json; with ``baselines`` (their training runs' summaries) ``baselines.md`` and
    ``learners.json`` (:mod:`cnnav.jobs.baseline_report`), with ``curves``
    (:func:`~cnnav.jobs.baseline_report.learning_curves`) ``learning_curve.*``. ``trajectories``: by (policy, sequence), the first seed's, for the
    Figs. 8-9 panels. Without ``figures`` matplotlib is not imported (a sweep's per-cell
    reports, ``compare --no-figures``: 0.3 s of a process's start)."""
    if figures:
        from cnnav.draw.compare import plot_headings, plot_metric

    episodes = sorted(episodes, key=episode_order)
    # the seeds that ran an episode (an interrupted compare may not have reached them all)
    ran = {e.spec.seed for e in episodes}
    seeds = [s for s in seeds if s in ran]
    atomic_write_json(out / "episodes.json", [e.to_json() for e in episodes])
    wanted = heading_tables(config)
    tables = compare_tables(episodes, list(config.test.sequences),
                            table5=any(t.name == "table5" for t, _ in wanted))
    md = []
    for name, (metric, _) in METRICS.items():
        rows = getattr(tables, name)
        text = sequence_markdown(TITLES[name], rows)
        md.append(text)
        atomic_write_text(out / f"{name}.md", text)
        atomic_write_text(out / f"{name}.csv", sequence_csv(rows))
        atomic_write_json(out / f"{name}.json", {k: r.to_json() for k, r in rows.items()})
        if rows and figures:
            plot_metric(rows, metric, out / f"{metric}.png", len(seeds), config.test.max_actions)
    for table, _ in wanted:
        rows = getattr(tables, table.name)
        text = heading_markdown(rows, table)
        md.append(text)
        atomic_write_text(out / f"{table.name}.md", text)
        atomic_write_text(out / f"{table.name}.csv", heading_csv(rows))
        atomic_write_json(out / f"{table.name}.json", {k: r.to_json() for k, r in rows.items()})
        if figures and any(r.ours for r in rows.values()):
            plot_headings(episodes, table.name, table.title, out / f"{table.name}.png", table.paper)
    shares = gain_shares(episodes, config)
    if shares:
        text = shares_markdown(shares)
        md.append(text)
        atomic_write_text(out / "shares.md", text)
        atomic_write_json(out / "shares.json", {t: {r: {b: g.as_dict() for b, g in by.items()}
                                                     for r, by in rows.items()}
                                                 for t, rows in shares.items()})
    baselines = baselines or {}
    if baselines:
        from cnnav.jobs.baseline_report import baselines_markdown, column_results

        results = column_results(config, episodes, [t.name for t, _ in wanted])
        text = baselines_markdown(config, baselines, results)
        md.append(text)
        atomic_write_text(out / "baselines.md", text)
        atomic_write_json(out / "learners.json", {c: r.to_json() for c, r in results.items()})
    if curves:
        from cnnav.jobs.baseline_report import curves_markdown

        text = curves_markdown(curves)
        md.append(text)
        atomic_write_text(out / "learning_curve.md", text)
        atomic_write_json(out / "learning_curve.json", curves)
        if figures:
            from cnnav.draw.baseline import plot_learning_curves

            plot_learning_curves(curves, out / "learning_curve.png")
    if notes:
        md.insert(0, "".join(f"> note: {n}\n" for n in notes))
    atomic_write_text(out / "tables.md", "\n".join(md))
    panels = _panels(out, config, episodes, trajectories) if figures else []
    summary = CompareSummary(seeds=seeds, model=model, episodes=len(episodes), learning=learned,
                             tables=tables, figures=sorted(p.name for p in out.glob("*.png")),
                             panels=panels, baselines=baselines, shares=shares,
                             notes=list(notes))
    atomic_write_json(out / "summary.json", summary.to_json())
    return summary


def _panels(out, config, episodes: list[EpisodeResult], trajectories) -> list[str]:
    from cnnav.draw.trajectory import plot_panel

    made = []
    for seq, arena_path, name, title in (
        ("P0", config.arena, "fig8_P0.png", "Fig. 8: sequence P0, first seed"),
        *((t.name, arena, t.panel, t.panel_title) for t, arena in heading_tables(config)),
    ):
        items = []
        for pol in COMPARED_ORDER:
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
