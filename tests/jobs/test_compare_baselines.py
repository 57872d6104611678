"""``cnnav compare --baselines ppo``: a PPO column beside the paper's policies, same episodes,
seeds and caps; the training runs and their wall times beside the tables."""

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
from cnnav.rl.baseline import ppo_episode  # noqa: E402

TINY = ["learning.max_actions=100", "test.max_actions=40", "test.headings_deg=[0]",
        "baseline.n_steps=64", "baseline.batch_size=32", "baseline.n_epochs=2",
        "ceiling.table=null"]  # the PPO column beside the paper's three (the ceiling: test_compare)


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("compare_ppo")
    c = load_config(None, [f"output_dir={tmp}", *TINY])
    path, summary = run_compare(c, seeds=2, jobs=1, out=tmp / "run", baselines=("ppo",),
                                baseline_steps=128, figures=False)  # figures: below
    episodes = json.loads((path / "episodes.json").read_text())
    return c, path, summary, episodes


def test_ppo_plays_the_same_episodes_as_the_policies(compared):
    c, path, summary, episodes = compared
    ppo = [e for e in episodes if e["policy"] == "ppo"]
    fixed = [e for e in episodes if e["policy"] == "fixed"]
    key = ("seed", "sequence_name", "sequence", "arena", "heading_deg", "max_actions")
    assert sorted(tuple(map(str, (e[k] for k in key))) for e in ppo) == \
        sorted(tuple(map(str, (e[k] for k in key))) for e in fixed)
    assert len(ppo) == 2 * (4 + 2)  # seeds x (P0-P3 + two heading tables x one heading)
    assert summary.episodes == len(episodes) == 2 * (3 * 4 + 2 * 2) + len(ppo)


def test_ppo_column_in_every_table_and_the_paper_improvements_unchanged(compared):
    c, path, summary, episodes = compared
    t2 = (path / "table2.md").read_text()
    assert "| Random | Fixed | Learned | PPO |" in t2 and "| Impr. ppo % |" in t2
    assert "| Fixed | Learned | PPO | Paper fixed |" in (path / "table4.md").read_text()
    assert "| Fixed | Learned | PPO | Paper fixed |" in (path / "table5.md").read_text()
    assert "Actions in contact R / F / L / PPO" in (path / "table3.md").read_text()
    assert "ppo" in json.loads((path / "table2.json").read_text())["P0"]["ours"]
    # the paper's three policies get the improvements they would get without the baseline
    from cnnav.jobs.test import EpisodeResult

    eps = [EpisodeResult.from_json(e) for e in episodes]
    without = compare_tables([e for e in eps if e.spec.policy != "ppo"], list(c.test.sequences))
    for seq, row in summary.tables.table2.items():
        for p in POLICY_ORDER:
            assert row.ours[p].improvement == without.table2[seq].ours[p].improvement
        assert row.ours["ppo"].n == 2


def test_training_runs_and_wall_times_beside_the_tables(compared):
    c, path, summary, episodes = compared
    assert sorted(summary.baselines["ppo"]) == [0, 1]
    for seed in (0, 1):
        run = path / "baseline" / f"ppo-seed-{seed}"
        s = json.loads((run / "summary.json").read_text())
        assert s["actions"] == s["budget_actions"] == 128 and s["seed"] == seed
        assert json.loads((run / "manifest.json").read_text())["status"] == "complete"
        assert s == summary.baselines["ppo"][seed]
    md = (path / "baselines.md").read_text()
    assert "| PPO | 0 | 128 | drf |" in md and "Training wall time [s]" in md
    assert md in (path / "tables.md").read_text()
    saved = json.loads((path / "summary.json").read_text())["baselines"]["ppo"]
    assert saved["1"]["training_wall_s"] == summary.baselines["ppo"][1]["training_wall_s"]
    assert not (path / "baseline" / "ppo-seed-0" / "curves.png").exists()  # --no-figures


def test_the_figures_draw_the_ppo_column(compared, tmp_path, monkeypatch):
    """The report's figures, with a PPO bar in each metric's and a PPO box in each heading
    table's panels (the figures as drawn; their rendering to PNG: tests/jobs/test_compare.py)."""
    import cnnav.draw.compare as draw_compare
    from cnnav.jobs.report import write_report
    from cnnav.jobs.test import EpisodeResult

    drawn = {}

    def save_png(fig, path):  # what the report lists is what is in its directory
        drawn[path.name] = fig
        path.touch()
        return path

    monkeypatch.setattr(draw_compare, "save_png", save_png)
    c, path, summary, episodes = compared
    eps = [EpisodeResult.from_json(e) for e in episodes]
    again = write_report(tmp_path, c, eps, {}, summary.learning, summary.seeds, None,
                         figures=True, baselines=summary.baselines)
    assert again.figures == ["actions.png", "collisions.png", "table4.png", "table5.png"]
    assert again.tables == summary.tables
    for name in ("actions.png", "collisions.png"):
        _, labels = drawn[name].axes[0].get_legend_handles_labels()
        assert [x for x in labels if x in COMPARED_ORDER] == ["random", "fixed", "learned",
                                                             "ppo"], name
    for name in ("table4.png", "table5.png"):
        for ax in drawn[name].axes:
            assert [t.get_text().split("\n")[0] for t in ax.get_xticklabels()] == [
                "fixed", "learned", "ppo"], name


def test_a_compare_episode_is_what_the_saved_model_plays(compared):
    c, path, summary, episodes = compared
    spec = next(s for s in episode_specs(c, 1, None, ("ppo",)) if s.sequence_name == "P2")
    model_zip = (path / "baseline" / "ppo-seed-1" / "model.zip").read_bytes()
    result, _ = ppo_episode(c.model_copy(update={"seed": 1}), spec, model_zip)
    saved = next(e for e in episodes if e["policy"] == "ppo" and e["seed"] == 1
                 and e["sequence_name"] == "P2")
    assert {**result.to_json(), "wall_s": 0} == {**saved, "wall_s": 0}
