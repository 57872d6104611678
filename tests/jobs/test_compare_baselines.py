"""``cnnav compare --baselines learned-task,sac,ppo``: their columns beside the paper's policies
(the deep-RL ones deterministic and sampled), same episodes, seeds and caps; the training runs
and their wall times, every column, the 2 x 2 and the learning curves beside the tables."""

from __future__ import annotations

import importlib.util
import json

import pytest

# find_spec, not importorskip: importing SB3 (and torch, 1.5 s) at collection would cost every
# xdist worker that time; the tests import it when they run
if importlib.util.find_spec("stable_baselines3") is None:
    pytest.skip("needs the rl extra: pip install 'cnnav[rl]'", allow_module_level=True)
pytestmark = pytest.mark.slow  # started first (see tests/conftest.py)

from cnnav.config import load_config  # noqa: E402
from cnnav.evaluation import COMPARED_ORDER, POLICY_ORDER  # noqa: E402
from cnnav.jobs.compare import episode_specs, run_compare  # noqa: E402
from cnnav.jobs.report import compare_tables  # noqa: E402
from cnnav.rl.baseline import baseline_episode  # noqa: E402

TINY = ["learning.max_actions=100", "test.max_actions=40", "test.headings_deg=[0]",
        "baseline.ppo.n_steps=64", "baseline.ppo.batch_size=32", "baseline.ppo.n_epochs=2",
        "baseline.sac.learning_starts=40", "baseline.sac.batch_size=16",
        "baseline.curve_points=2",
        "ceiling.table=null"]  # the baselines beside the paper's three (the ceiling: test_compare)
BASELINES = ("learned-task", "sac", "ppo")
#: the deep-RL columns: deterministic and sampled
SB3_COLUMNS = ("sac", "sac-stoch", "ppo", "ppo-stoch")


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("compare_baselines")
    c = load_config(None, [f"output_dir={tmp}", *TINY])
    path, summary = run_compare(c, seeds=2, jobs=1, out=tmp / "run", baselines=BASELINES,
                                baseline_steps=64, figures=False)  # figures: below
    episodes = json.loads((path / "episodes.json").read_text())
    return c, path, summary, episodes


def test_the_baselines_play_the_same_episodes_as_the_policies(compared):
    c, path, summary, episodes = compared
    fixed = [e for e in episodes if e["policy"] == "fixed"]
    key = ("seed", "sequence_name", "sequence", "arena", "heading_deg", "max_actions")
    for col in ("learned-task", *SB3_COLUMNS):
        mine = [e for e in episodes if e["policy"] == col]
        assert sorted(tuple(map(str, (e[k] for k in key))) for e in mine) == \
            sorted(tuple(map(str, (e[k] for k in key))) for e in fixed), col
    n = 2 * (4 + 2)  # seeds x (P0-P3 + two heading tables x one heading)
    assert summary.episodes == len(episodes) == 2 * (3 * 4 + 2 * 2) + 5 * n


def test_baseline_columns_in_every_table_and_the_paper_improvements_unchanged(compared):
    c, path, summary, episodes = compared
    t2 = (path / "table2.md").read_text()
    head = "| Random | Fixed | Learned | Learned (task) | SAC | SAC stoch. | PPO | PPO stoch. |"
    assert head in t2 and "| Impr. sac-stoch % |" in t2
    for t in ("table4", "table5"):
        assert ("| Fixed | Learned | Learned (task) | SAC | SAC stoch. | PPO | PPO stoch. | "
                "Paper fixed |") in (path / f"{t}.md").read_text()
    assert "Actions in contact R / F / L / LEARNED-TASK / SAC / SAC-STOCH / PPO / PPO-STOCH" \
        in (path / "table3.md").read_text()
    assert "sac-stoch" in json.loads((path / "table2.json").read_text())["P0"]["ours"]
    # the paper's three policies get the improvements they would get without the baselines
    from cnnav.jobs.test import EpisodeResult

    eps = [EpisodeResult.from_json(e) for e in episodes]
    without = compare_tables([e for e in eps if e.spec.policy in POLICY_ORDER],
                             list(c.test.sequences))
    for seq, row in summary.tables.table2.items():
        for p in POLICY_ORDER:
            assert row.ours[p].improvement == without.table2[seq].ours[p].improvement
        assert row.ours["ppo"].n == 2


def test_training_runs_and_wall_times_beside_the_tables(compared):
    c, path, summary, episodes = compared
    assert list(summary.baselines) == ["learned", "learned-task", "sac", "ppo"]
    for name in ("sac", "ppo"):
        assert sorted(summary.baselines[name]) == [0, 1]
        for seed in (0, 1):
            run = path / "baseline" / f"{name}-seed-{seed}"
            s = json.loads((run / "summary.json").read_text())
            assert s["actions"] == s["budget_actions"] == 64 and s["seed"] == seed
            assert s["reward"] == "task" and s["algorithm"] == name
            assert json.loads((run / "manifest.json").read_text())["status"] == "complete"
            assert s == summary.baselines[name][seed]
    from cnnav.config import load_config as read

    assert read(path / "learn-task" / "seed-1" / "config.yaml").learning.signal == "task"
    assert read(path / "learn" / "seed-1" / "config.yaml").learning.signal == "drf"
    md = (path / "baselines.md").read_text()
    assert "| SAC | 0 | 64 | task |" in md and "Training wall time [s]" in md
    assert "| Learned (task) | 1 | 100 | task |" in md and "| Learned | 0 | 100 | drf |" in md
    assert md in (path / "tables.md").read_text()
    saved = json.loads((path / "summary.json").read_text())["baselines"]["sac"]
    assert saved["1"]["training_wall_s"] == summary.baselines["sac"][1]["training_wall_s"]
    assert not (path / "baseline" / "sac-seed-0" / "curves.png").exists()  # --no-figures


def test_every_column_and_the_two_by_two(compared):
    """baselines.md's tables hold the columns' own numbers (recomputed from the episodes)."""
    c, path, summary, episodes = compared
    learners = json.loads((path / "learners.json").read_text())
    for col in ("learned", "learned-task", "sac", "sac-stoch"):
        eps = [e for e in episodes if e["policy"] == col and e["sequence_name"] in
               c.test.sequences]
        per_seed = [sum(e["actions"] for e in eps if e["seed"] == s) / 4 for s in (0, 1)]
        assert learners[col]["actions_mean"] == pytest.approx(sum(per_seed) / 2)
        assert learners[col]["finished"] == sum(e["finished"] for e in eps)
        assert learners[col]["runs"] == 8
    md = (path / "baselines.md").read_text()
    two = md.split("2 x 2")[1]
    lines = [x for x in two.splitlines() if x.startswith(("| motor map", "| SAC"))]
    assert lines[0].startswith("| motor map | Learned: ") and "| Learned (task): " in lines[0]
    assert lines[1].startswith("| SAC | – | SAC: ") and "SAC stoch.: " in lines[1]


def test_the_learning_curves(compared):
    """Every learner at half its budget (a model of that many actions) and at its end (the
    compare's own column)."""
    c, path, summary, episodes = compared
    curves = json.loads((path / "learning_curve.json").read_text())
    assert list(curves["learners"]) == ["learned", "learned-task", "sac", "ppo"]
    assert [p["actions"] for p in curves["learners"]["sac"]] == [32, 64]
    assert [p["actions"] for p in curves["learners"]["learned"]] == [50, 100]
    final = curves["learners"]["ppo"][-1]
    assert final["mean"] == pytest.approx(
        json.loads((path / "learners.json").read_text())["ppo"]["actions_mean"])
    assert all(p["runs"] == 8 and p["seeds"] == 2 for v in curves["learners"].values()
               for p in v)
    assert "| SAC | 32 |" in (path / "learning_curve.md").read_text()


def test_the_figures_draw_the_baseline_columns(compared, tmp_path, monkeypatch):
    """The report's figures, with a bar per column in each metric's, a box per column in
    each heading table's panels, and a line per learner in the learning curves (the figures
    as drawn; their rendering to PNG: tests/jobs/test_compare.py)."""
    import cnnav.draw.baseline as draw_baseline
    import cnnav.draw.compare as draw_compare
    from cnnav.jobs.report import write_report
    from cnnav.jobs.test import EpisodeResult

    drawn = {}

    def save_png(fig, path):  # what the report lists is what is in its directory
        drawn[path.name] = fig
        path.touch()
        return path

    monkeypatch.setattr(draw_compare, "save_png", save_png)
    monkeypatch.setattr(draw_baseline, "save_png", save_png)
    c, path, summary, episodes = compared
    eps = [EpisodeResult.from_json(e) for e in episodes]
    curves = json.loads((path / "learning_curve.json").read_text())
    again = write_report(tmp_path, c, eps, {}, summary.learning, summary.seeds, None,
                         figures=True, baselines=summary.baselines, curves=curves)
    assert again.figures == ["actions.png", "collisions.png", "learning_curve.png",
                             "table4.png", "table5.png"]
    assert again.tables == summary.tables
    cols = ["random", "fixed", "learned", "learned-task", *SB3_COLUMNS]
    for name in ("actions.png", "collisions.png"):
        _, labels = drawn[name].axes[0].get_legend_handles_labels()
        assert [x for x in labels if x in COMPARED_ORDER] == cols, name
    for name in ("table4.png", "table5.png"):
        for ax in drawn[name].axes:
            assert [t.get_text().split("\n")[0] for t in ax.get_xticklabels()] == cols[1:], name
    _, labels = drawn["learning_curve.png"].axes[0].get_legend_handles_labels()
    assert labels[:4] == ["Learned", "Learned (task)", "SAC", "PPO"]


def test_a_compare_episode_is_what_the_saved_model_plays(compared):
    c, path, summary, episodes = compared
    spec = next(s for s in episode_specs(c, 1, None, ("sac-stoch",)) if s.sequence_name == "P2")
    model_zip = (path / "baseline" / "sac-seed-1" / "model.zip").read_bytes()
    result, _ = baseline_episode(c.model_copy(update={"seed": 1}), spec, model_zip)
    saved = next(e for e in episodes if e["policy"] == "sac-stoch" and e["seed"] == 1
                 and e["sequence_name"] == "P2")
    assert {**result.to_json(), "wall_s": 0} == {**saved, "wall_s": 0}
