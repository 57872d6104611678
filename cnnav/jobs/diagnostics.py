"""The learning runs' diagnostics side by side, one row per seed (``learning.md``, ``.csv``,
``.json`` of a compare run): targets found, the in-contact rate of the last 1,000 actions,
the final mean sigma, the patterns and how many were used fewer than 20 times, the median k
sum (see :mod:`cnnav.recording.diagnostics`)."""

from __future__ import annotations

import csv
import io
from dataclasses import asdict, dataclass
from pathlib import Path

from cnnav.jobs.learn import LearnSummary
from cnnav.runs import atomic_write_json, atomic_write_text


@dataclass(frozen=True)
class LearningRow:
    """One seed's learning run. Rates in [0, 1]; None where the run had no action (or its
    summary no diagnostics)."""

    seed: int
    actions: int
    targets_found: int
    in_contact_rate_last_block: float | None
    final_mean_sigma: float | None
    patterns: int
    patterns_rare: int | None
    median_k_sum: float | None
    stop_reason: str


#: (column title, row field, format) of the Markdown table
_COLUMNS = (
    ("Seed", "seed", "{}"),
    ("Actions", "actions", "{}"),
    ("Targets", "targets_found", "{}"),
    ("In contact, last 1,000 %", "in_contact_rate_last_block", "pct"),
    ("Final mean σ", "final_mean_sigma", "{:.3g}"),
    ("Patterns", "patterns", "{}"),
    ("Used < 20 times", "patterns_rare", "{}"),
    ("Median k sum", "median_k_sum", "{:.3g}"),
    ("Stop", "stop_reason", "{}"),
)


def learning_rows(summaries: dict[int, LearnSummary]) -> list[LearningRow]:
    """One row per seed, in seed order."""
    rows = []
    for seed in sorted(summaries):
        s = summaries[seed]
        d = s.diagnostics
        rows.append(LearningRow(
            seed=seed, actions=s.actions, targets_found=s.targets_found,
            in_contact_rate_last_block=d.last_in_contact_rate if d else None,
            final_mean_sigma=d.final_mean_sigma if d else None,
            patterns=s.patterns, patterns_rare=d.patterns_rare if d else None,
            median_k_sum=d.k_sum.median if d else None, stop_reason=s.stop_reason))
    return rows


def _cell(value, fmt: str) -> str:
    if value is None:
        return "–"
    if fmt == "pct":
        return f"{100 * value:.1f}"
    return fmt.format(value)


def learning_markdown(rows: list[LearningRow]) -> str:
    head = "| " + " | ".join(t for t, _, _ in _COLUMNS) + " |"
    sep = "|" + "---|" * len(_COLUMNS)
    body = ["| " + " | ".join(_cell(getattr(r, f), fmt) for _, f, fmt in _COLUMNS) + " |"
            for r in rows]
    return "\n".join(["*Learning runs* (per seed; in contact: fraction of actions ending in "
                      "contact with a wall or obstacle).", "", head, sep, *body]) + "\n"


def learning_csv(rows: list[LearningRow]) -> str:
    buf = io.StringIO()
    names = list(LearningRow.__dataclass_fields__)
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    for r in rows:
        w.writerow(["" if getattr(r, n) is None else getattr(r, n) for n in names])
    return buf.getvalue()


def write_learning_table(out: Path, summaries: dict[int, LearnSummary]) -> list[LearningRow]:
    """Write ``learning.md``, ``learning.csv``, ``learning.json`` (one row per seed) into
    ``out``; nothing when there is no learning run (a compare with ``--model``)."""
    rows = learning_rows(summaries)
    if not rows:
        return rows
    atomic_write_text(out / "learning.md", learning_markdown(rows))
    atomic_write_text(out / "learning.csv", learning_csv(rows))
    atomic_write_json(out / "learning.json", {str(r.seed): asdict(r) for r in rows})
    return rows
