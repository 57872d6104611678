"""The baselines' part of a compare's report (``baselines.md``, ``learners.json``,
``learning_curve.*``): the training runs, every column's learner with its results, the 2 x 2
of learner (motor map, SAC) and reward (DRF, task), the reflex-weight ablation, and the
learning curves (test actions against training actions).

Each column's result over Tables 2-3's sequences is the mean over seeds of the seed's mean
actions over P0-P3 (an unfinished run counts with its cap), with the 95 % CI over seeds and
the sequences finished of all run; the heading tables add their mean steps and unfinished
runs.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from cnnav.config import ExperimentConfig
from cnnav.evaluation import (
    BASELINE_ORDER,
    COMPARED_ORDER,
    LABELS,
    LEARNER_REWARD,
    SB3_BASELINES,
    STOCHASTIC,
    stat,
)
from cnnav.jobs.test import EpisodeResult

#: what a column is (learner, reward, action, observation), for the paper's policies and bounds
_KNOWN = {
    "random": ("none: random k per pattern", "–", "reflex weights (per pattern)", "stimuli"),
    "fixed": ("none: the paper's fixed k", "–", "reflex weights (fixed)", "stimuli"),
    "ceiling": ("CMA-ES table (a bound)", "Table 2 actions", "reflex weights (per context)",
                "stimuli"),
    "oracle": ("CMA-ES table in the test arena (a bound)", "Table 4 steps",
               "reflex weights (per context)", "stimuli"),
}


def describe(column: str, config: ExperimentConfig) -> dict[str, str]:
    """What the column ``column`` is: its learner, reward, action, observation and how it is
    played (deterministic or sampled)."""
    if column in _KNOWN:
        learner, reward, action, obs = _KNOWN[column]
    elif column in ("learned", "learned-task"):
        signal = "task" if column == "learned-task" else config.learning.signal
        learner, reward = "motor map (Eq. 4-5)", signal
        action, obs = "reflex weights (per pattern)", "stimuli -> RD-CNN pattern"
    else:
        from cnnav.rl.baseline import VARIANTS, parse_column

        name, stochastic = parse_column(column)
        v = VARIANTS[name]
        learner, reward = v.algo.upper(), v.reward_of(config)
        action = "reflex weights (k_o, k_a, k_p)" if v.action == "weights" else "rotation A_F"
        obs = "stimuli + true pose and target (UPPER BOUND)" if v.pose else "stimuli"
        return {"learner": learner, "reward": reward, "action": action, "observation": obs,
                "played": "sampled" if stochastic else "deterministic"}
    return {"learner": learner, "reward": reward, "action": action, "observation": obs,
            "played": "deterministic"}


@dataclass(frozen=True)
class ColumnResult:
    """A column's results: Tables 2-3's sequences (the per-seed mean actions over them:
    mean, CI over seeds; sequences finished of runs), each heading table's mean steps and
    unfinished runs."""

    column: str
    seeds: int
    actions_mean: float
    actions_ci95: float | None
    finished: int
    runs: int
    per_seed_finished: dict[int, int]
    headings: dict[str, dict]

    def text(self) -> str:
        ci = "" if self.actions_ci95 is None else f" ± {self.actions_ci95:.0f}"
        return f"{self.actions_mean:.0f}{ci} ({self.finished}/{self.runs} finished)"

    def to_json(self) -> dict:
        return asdict(self) | {"per_seed_finished": {str(k): v for k, v in
                                                     self.per_seed_finished.items()}}


def sequence_result(episodes: list[EpisodeResult], sequences) -> tuple:
    """(per-seed mean actions, finished per seed, runs) of episodes on ``sequences``."""
    by: dict[int, list[EpisodeResult]] = {}
    for e in episodes:
        if e.spec.sequence_name in sequences:
            by.setdefault(e.spec.seed, []).append(e)
    means = {s: sum(e.actions for e in v) / len(v) for s, v in sorted(by.items())}
    finished = {s: sum(e.finished for e in v) for s, v in sorted(by.items())}
    return means, finished, sum(len(v) for v in by.values())


def column_results(config: ExperimentConfig, episodes: list[EpisodeResult],
                   heading_names=()) -> dict[str, ColumnResult]:
    """:class:`ColumnResult` of every column with episodes on Tables 2-3's sequences."""
    seqs = list(config.test.sequences)
    out = {}
    for col in COMPARED_ORDER:
        eps = [e for e in episodes if e.spec.policy == col]
        means, finished, runs = sequence_result(eps, seqs)
        if not means:
            continue
        st = stat(means.values())
        heads = {}
        for name in heading_names:
            h = [e for e in eps if e.spec.sequence_name == name]
            if h:
                heads[name] = {"steps_mean": stat(e.actions for e in h).mean,
                               "unfinished": sum(not e.finished for e in h), "runs": len(h)}
        out[col] = ColumnResult(col, len(means), st.mean, st.ci95, sum(finished.values()),
                                runs, finished, heads)
    return out


def learners_markdown(config: ExperimentConfig, results: dict[str, ColumnResult]) -> str:
    """Every column: what it is and its results."""
    heads = sorted({h for r in results.values() for h in r.headings})
    lines = ["### Every column: learner, reward, action, observation, results", "",
             "P0-P3: the mean over seeds of each seed's mean actions over the sequences "
             "(± 95 % CI; unfinished runs count with the cap), the sequences finished.", "",
             "| Column | Learner | Reward | Action | Observation | Played | P0-P3 actions "
             "(finished) | " + " | ".join(f"{h} steps (unfinished)" for h in heads) + " |",
             "|---|---|---|---|---|---|---|" + "---|" * len(heads)]
    for col, r in results.items():
        d = describe(col, config)
        cells = [LABELS[col], d["learner"], d["reward"], d["action"], d["observation"],
                 d["played"], r.text()]
        for h in heads:
            x = r.headings.get(h)
            cells.append("–" if x is None else
                         f"{x['steps_mean']:.0f} ({x['unfinished']}/{x['runs']})")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def two_by_two(config: ExperimentConfig, results: dict[str, ColumnResult]
               ) -> dict[str, dict[str, list[str]]]:
    """The 2 x 2 of learner (motor map, SAC) and reward (DRF, task): per learner and reward
    the columns that fill the cell (deterministic first, then the sampled one)."""
    cells: dict[str, dict[str, list[str]]] = {}
    for col in results:
        base = col.removesuffix(STOCHASTIC) if col.endswith(STOCHASTIC) else col
        if base not in LEARNER_REWARD:
            continue
        learner, reward = LEARNER_REWARD[base]
        if learner == "PPO":
            continue
        if reward is None:
            reward = config.learning.signal if base == "learned" else config.baseline.reward
        if reward not in ("drf", "task"):
            continue
        cell = cells.setdefault(learner, {}).setdefault(reward, [])
        if not any(c.removesuffix(STOCHASTIC) != base for c in cell):
            cell.append(col)
    return cells


def two_by_two_markdown(config: ExperimentConfig, results: dict[str, ColumnResult]) -> str:
    """:func:`two_by_two` as Markdown (empty if no cell is filled)."""
    cells = two_by_two(config, results)
    if not cells:
        return ""
    lines = ["### Learner against reward (2 x 2): P0-P3 actions (finished)", "",
             "Which decides the result, the learner or its reward? The motor map learns "
             "with Eq. 5 from DRF (the paper) or from the task reward (learned-task); SAC "
             "from either, on the same six stimuli.", "",
             "| Learner | DRF | task |", "|---|---|---|"]
    for learner in ("motor map", "SAC"):
        row = cells.get(learner, {})
        out = []
        for reward in ("drf", "task"):
            cols = row.get(reward, [])
            out.append("; ".join(f"{LABELS[c]}: {results[c].text()}" for c in cols) or "–")
        lines.append(f"| {learner} | " + " | ".join(out) + " |")
    return "\n".join(lines) + "\n"


def ablation_markdown(results: dict[str, ColumnResult]) -> str:
    """The reflex-weight ablation: each algorithm with the rotation as its action and with
    the three reflex weights (the paper's action space), deterministic and sampled."""
    rows = []
    for algo in ("sac", "ppo"):
        for name, action in ((algo, "rotation A_F"),
                             (f"{algo}-weights", "reflex weights (k_o, k_a, k_p)")):
            det, sto = results.get(name), results.get(name + STOCHASTIC)
            if det or sto:
                rows.append(f"| {algo.upper()} | {action} | {det.text() if det else '–'} | "
                            f"{sto.text() if sto else '–'} |")
    if not any("weights" in r for r in rows):
        return ""
    return "\n".join(["### The paper's action space as an ablation: P0-P3 actions (finished)",
                      "", "| Algorithm | Action | Deterministic | Sampled |",
                      "|---|---|---|---|", *rows]) + "\n"


def training_markdown(baselines: dict[str, dict[int, dict]]) -> str:
    """The training runs: per learner and seed, the budget, the actions taken, targets and
    contact events while training, the training wall time and where it went."""
    lines = ["### Training runs (learning arena; the motor map learns for learning.max_actions)",
             "", "| Learner | Seed | Budget [actions] | Reward | Targets while training | "
             "Contact events while training | Training wall time [s] | of it: gradient "
             "steps / env steps / rest [s] |",
             "|---|---|---|---|---|---|---|---|"]
    for name, runs in baselines.items():
        label = LABELS.get(name, name)
        for seed in sorted(runs):
            r = runs[seed]
            t = r.get("time_split_s")
            split = ("–" if not t else f"{t['gradient_steps']:.1f} / {t['env_steps']:.1f} / "
                     f"{t['rest']:.1f}")
            lines.append(f"| {label} | {seed} | {r['budget_actions']} | {r['reward']} | "
                         f"{r['targets_found']} | {r['collisions']} | "
                         f"{r['training_wall_s']:.1f} | {split} |")
        walls = [runs[s]["training_wall_s"] for s in runs]
        if walls:
            lines.append(f"| {label} | mean | | | | | {sum(walls) / len(walls):.1f} | |")
    return "\n".join(lines) + "\n"


def baselines_markdown(config: ExperimentConfig, baselines: dict[str, dict[int, dict]],
                       results: dict[str, ColumnResult]) -> str:
    """baselines.md: the training runs, every column, the 2 x 2, the ablation."""
    parts = [training_markdown(baselines)]
    if any(c in BASELINE_ORDER for c in results):
        parts += [learners_markdown(config, results), two_by_two_markdown(config, results),
                  ablation_markdown(results)]
    return "\n".join(p for p in parts if p)


# --------------------------------------------------------------------------- learning curves
def learning_curves(config: ExperimentConfig, episodes: list[EpisodeResult],
                    curve_eps: dict[str, dict[int, list[EpisodeResult]]],
                    plan: dict[str, tuple[int, ...]], baseline_actions: int) -> dict:
    """Per learner (a column of ``plan``): its P0-P3 test result after each share of its
    training budget (``curve_eps``: the episodes of the models after those actions; the last
    point is the compare's own column, after the whole budget): actions (mean ± CI over
    seeds of the seed's mean over P0-P3) and sequences finished."""
    seqs = list(config.test.sequences)
    out = {}
    for learner, steps in plan.items():
        final = (baseline_actions if learner in SB3_BASELINES
                 else config.learning.max_actions)
        points = []
        runs_at = [(step, curve_eps.get(learner, {}).get(step, [])) for step in steps]
        runs_at.append((final, [e for e in episodes if e.spec.policy == learner]))
        for step, eps in runs_at:
            means, finished, runs = sequence_result(eps, seqs)
            if not means:
                continue
            st = stat(means.values())
            points.append({"actions": step, "seeds": len(means), "mean": st.mean,
                           "ci95": st.ci95, "finished": sum(finished.values()), "runs": runs})
        if points:
            out[learner] = points
    return {"cap": config.test.max_actions, "sequences": seqs, "learners": out}


def merge_curves(curves: list[dict]) -> dict:
    """The learning curves of several compares (each :func:`learning_curves`) as one: a
    learner's points from every run, sorted by training actions; at a number of actions two
    runs share (the same learner, seeds and budget) the first run's point is kept. The runs'
    caps and sequences must agree (else ValueError)."""
    caps = {c["cap"] for c in curves}
    seqs = {tuple(c["sequences"]) for c in curves}
    if len(caps) != 1 or len(seqs) != 1:
        raise ValueError(f"the runs' caps {sorted(caps)} or sequences {sorted(seqs)} differ")
    learners: dict[str, dict[int, dict]] = {}
    for c in curves:
        for name, points in c["learners"].items():
            mine = learners.setdefault(name, {})
            for p in points:
                mine.setdefault(p["actions"], p)
    return {"cap": caps.pop(), "sequences": list(seqs.pop()),
            "learners": {n: [pts[a] for a in sorted(pts)] for n, pts in learners.items()}}


def curves_markdown(curves: dict) -> str:
    """The learning curves as a table: a row per learner and point."""
    lines = ["### Learning curves: P0-P3 test actions against training actions", "",
             "| Learner | Training actions | P0-P3 actions (mean ± 95 % CI over seeds) | "
             "Finished |", "|---|---|---|---|"]
    for learner, points in curves["learners"].items():
        for p in points:
            ci = "" if p["ci95"] is None else f" ± {p['ci95']:.0f}"
            lines.append(f"| {LABELS[learner]} | {p['actions']} | {p['mean']:.0f}{ci} | "
                         f"{p['finished']}/{p['runs']} |")
    return "\n".join(lines) + "\n"
