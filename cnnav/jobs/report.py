"""Tables 2-4 and the comparison figures from a list of episodes (``cnnav compare``)."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from types import SimpleNamespace

from cnnav.config import ExperimentConfig
from cnnav.evaluation import (
    PAPER_TABLE2,
    PAPER_TABLE3,
    PAPER_TABLE4,
    POLICY_ORDER,
    improvement,
    stat,
)
from cnnav.robot.placement import load_placed_arena
from cnnav.runs import atomic_write_json, atomic_write_text

METRICS = {"table2": ("actions", PAPER_TABLE2), "table3": ("collisions", PAPER_TABLE3)}


def sequence_table(episodes: list[dict], sequences, metric: str, paper: dict) -> dict:
    """Per sequence and policy: stats over seeds, unfinished runs, improvement (from means)."""
    rows = {}
    for seq in sequences:
        cells = {}
        for pol in POLICY_ORDER:
            eps = [e for e in episodes if e["sequence_name"] == seq and e["policy"] == pol]
            if not eps:
                continue
            s = stat(e[metric] for e in eps)
            cells[pol] = {**s.as_dict(), "unfinished": sum(not e["finished"] for e in eps),
                          "values": [e[metric] for e in eps]}
        if not cells:
            continue
        imp = improvement({p: c["mean"] for p, c in cells.items()})
        for p in cells:
            cells[p]["improvement"] = imp[p]
        ref = paper.get(seq)
        rows[seq] = {"ours": cells,
                     "paper": ref, "paper_improvement": improvement(ref) if ref else None}
    return rows


def table4(episodes: list[dict]) -> dict:
    """Second arena, initial headings: mean and std per policy over every run (and the 95 %
    CI of the per-seed means)."""
    out = {}
    for key, metric in (("steps", "actions"), ("collisions", "collisions")):
        row = {}
        for pol in ("fixed", "learned"):
            eps = [e for e in episodes if e["sequence_name"] == "table4" and e["policy"] == pol]
            if not eps:
                continue
            seeds = sorted({e["seed"] for e in eps})
            per_seed = [stat(e[metric] for e in eps if e["seed"] == s).mean for s in seeds]
            s = stat(e[metric] for e in eps)
            row[pol] = {"mean": s.mean, "std": s.std, "n": s.n,
                        "unfinished": sum(not e["finished"] for e in eps),
                        "seed_means_ci95": stat(per_seed).ci95, "seeds": len(seeds)}
        out[key] = {"ours": row, "paper": {p: {"mean": m, "std": sd}
                                           for p, (m, sd) in PAPER_TABLE4[key].items()}}
    return out


def _fmt(c: dict) -> str:
    text = f"{c['mean']:.1f}" if c["n"] <= 1 else f"{c['mean']:.1f} ± {c['ci95']:.1f}"
    return text + (f" ({c['unfinished']}/{c['n']} unfinished)" if c["unfinished"] else "")


def sequence_markdown(title: str, rows: dict) -> str:
    head = ("| Sequence | Random | Fixed | Learned | Impr. random % | Impr. fixed % | "
            "Impr. learned % | Paper R / F / L | Paper impr. % R / F / L |")
    lines = [f"### {title}", "", head, "|" + "---|" * 9]
    for seq, r in rows.items():
        o = r["ours"]
        vals = [_fmt(o[p]) if p in o else "–" for p in POLICY_ORDER]
        imps = [f"{o[p]['improvement']:.1f}" if p in o else "–" for p in POLICY_ORDER]
        if r["paper"]:
            pv = " / ".join(str(r["paper"][p]) for p in POLICY_ORDER)
            pi = " / ".join(f"{r['paper_improvement'][p]:.1f}" for p in POLICY_ORDER)
        else:
            pv = pi = "–"
        lines.append(f"| {seq} | " + " | ".join(vals + imps + [pv, pi]) + " |")
    return "\n".join(lines) + "\n"


def sequence_csv(rows: dict) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["sequence", "policy", "mean", "std", "ci95", "n", "unfinished", "improvement",
                "paper", "paper_improvement"])
    for seq, r in rows.items():
        for p, c in r["ours"].items():
            w.writerow([seq, p, f"{c['mean']:.4g}", f"{c['std']:.4g}", f"{c['ci95']:.4g}", c["n"],
                        c["unfinished"], f"{c['improvement']:.4g}",
                        r["paper"][p] if r["paper"] else "",
                        f"{r['paper_improvement'][p]:.4g}" if r["paper"] else ""])
    return buf.getvalue()


def table4_markdown(t4: dict) -> str:
    lines = ["### Table 4: second arena, initial headings (mean ± std over runs)", "",
             "| | Fixed | Learned | Paper fixed | Paper learned |", "|---|---|---|---|---|"]
    for key, r in t4.items():
        cells = []
        for p in ("fixed", "learned"):
            c = r["ours"].get(p)
            if c is None:
                cells.append("–")
                continue
            unf = f" ({c['unfinished']}/{c['n']} unfinished)" if c["unfinished"] else ""
            cells.append(f"{c['mean']:.1f} ± {c['std']:.1f}{unf}")
        cells += [f"{r['paper'][p]['mean']:g} ± {r['paper'][p]['std']:g}" for p in ("fixed", "learned")]
        lines.append(f"| number of {key} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def table4_csv(t4: dict) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["metric", "policy", "mean", "std", "n", "unfinished", "seed_means_ci95",
                "paper_mean", "paper_std"])
    for key, r in t4.items():
        for p, c in r["ours"].items():
            w.writerow([key, p, f"{c['mean']:.4g}", f"{c['std']:.4g}", c["n"], c["unfinished"],
                        f"{c['seed_means_ci95']:.4g}", r["paper"][p]["mean"], r["paper"][p]["std"]])
    return buf.getvalue()


def write_report(out: Path, config: ExperimentConfig, episodes: list[dict], learned: dict,
                 seeds: list[int], model: str | None) -> dict:
    """Write tables (md, csv, json), episodes.json, figures and summary.json."""
    from cnnav.draw.compare import plot_metric, plot_table4
    from cnnav.draw.trajectory import plot_panel

    episodes = sorted(episodes, key=lambda e: (e["seed"], e["policy"], e["sequence_name"],
                                               e["heading_deg"] or 0.0))
    trajs = {(e["policy"], e["sequence_name"]): e.pop("trajectory") for e in episodes
             if "trajectory" in e}
    atomic_write_json(out / "episodes.json", episodes)
    seqs = list(config.test.sequences)
    tables = {}
    md = []
    for name, (metric, paper) in METRICS.items():
        rows = sequence_table(episodes, seqs, metric, paper)
        tables[name] = rows
        title = ("Table 2: actions to retrieve all targets (mean ± 95 % CI over seeds)"
                 if name == "table2" else "Table 3: collisions (mean ± 95 % CI over seeds)")
        text = sequence_markdown(title, rows)
        md.append(text)
        atomic_write_text(out / f"{name}.md", text)
        atomic_write_text(out / f"{name}.csv", sequence_csv(rows))
        atomic_write_json(out / f"{name}.json", rows)
        if rows:
            plot_metric(rows, metric, out / f"{metric}.png", len(seeds))
    t4 = table4(episodes)
    tables["table4"] = t4
    text = table4_markdown(t4)
    md.append(text)
    atomic_write_text(out / "table4.md", text)
    atomic_write_text(out / "table4.csv", table4_csv(t4))
    atomic_write_json(out / "table4.json", t4)
    if any(t4[k]["ours"] for k in t4):
        plot_table4(episodes, out / "table4.png")
    atomic_write_text(out / "tables.md", "\n".join(md))
    figures = _panels(out, config, episodes, trajs, plot_panel)
    summary = {
        "seeds": seeds,
        "model": model,
        "episodes": len(episodes),
        "learning": {str(s): learned[s]["summary"] | {"model": learned[s]["model"]}
                     for s in sorted(learned)},
        "tables": tables,
        "figures": sorted(p.name for p in out.glob("*.png")),
        "panels": figures,
    }
    atomic_write_json(out / "summary.json", summary)
    return summary


def _panels(out, config, episodes, trajs, plot_panel) -> list[str]:
    made = []
    for seq, arena_path, name, title in (
        ("P0", config.arena, "fig8_P0.png", "Fig. 8: sequence P0, first seed"),
        ("table4", config.test.second_arena, "fig9_second_arena.png",
         "Fig. 9: second arena, first heading, first seed"),
    ):
        items = []
        for pol in POLICY_ORDER:
            t = trajs.get((pol, seq))
            if t is None:
                continue
            res = next(e for e in episodes if e["policy"] == pol and e["sequence_name"] == seq
                       and e["seed"] == min(x["seed"] for x in episodes))
            items.append((res, SimpleNamespace(**t)))
        if items:
            arena = load_placed_arena(arena_path, config.robot.body)
            plot_panel(arena, items, out / name, title)
            made.append(name)
    return made
