import json

import pytest
from typer.testing import CliRunner

from cnnav.cli import app
from cnnav.config import load_config
from cnnav.evaluation import improvement
from cnnav.jobs.compare import episode_specs, run_compare
from cnnav.jobs.report import compare_tables
from cnnav.jobs.test import EpisodeResult

pytestmark = pytest.mark.slow  # started first (see tests/conftest.py)

#: the end-to-end run: every file, on small budgets
TINY = ["learning.max_actions=300", "test.max_actions=60", "test.headings_deg=[0,180]"]
COMPARE_FIGURES = [
    "actions.png",
    "collisions.png",
    "fig8_P0.png",
    "fig9_second_arena.png",
    "table4.png",
    "table5.png",
    "third_arena.png",
]
TABLES = ("table2", "table3", "table4", "table5")


@pytest.fixture(scope="module")
def compared(tmp_path_factory, repo):
    """Every file of a compare run; the learning runs' figures are drawn by a stand-in that
    names them (they are tested in tests/draw: twenty PNGs here would cost a few seconds).
    In this process (``jobs=1``): a process pool's fork server and workers would cost ~2 s
    of CPU for the same results (pool and inline give the same tasks:
    test_sweep_signals.py; compare in a pool, and its signals: test_compare_signals.py)."""
    import cnnav.draw.learning as learning

    tmp = tmp_path_factory.mktemp("compare")
    c = load_config(repo / "configs" / "default.yaml", [f"output_dir={tmp}", *TINY])
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(learning, "plot_learning", lambda curves, out, diagnostics=None, processes=1: [
            out / n for n in ("new_patterns.png", "weights.png", "reward.png",
                              "targets_collisions.png", "diagnostics.png")])
        path, summary = run_compare(c, seeds=2, jobs=1, out=tmp / "run")
    return c, path, summary


def test_compare_writes_every_table_and_figure(compared):
    c, path, summary = compared
    # per seed: 3 policies and the ceiling x 4 sequences, fixed, learned and the ceiling x 2
    # headings in each of two arenas
    assert summary.episodes == 2 * (4 * 4 + 3 * 2 * 2) and not summary.interrupted
    for name in TABLES:
        for ext in ("md", "csv", "json"):
            assert (path / f"{name}.{ext}").stat().st_size > 0
    for png in COMPARE_FIGURES:
        assert (path / png).read_bytes()[:4] == b"\x89PNG"
    assert summary.figures == COMPARE_FIGURES
    assert summary.panels == ["fig8_P0.png", "fig9_second_arena.png", "third_arena.png"]
    assert sorted(summary.learning) == [0, 1]
    assert summary.learning[1].model == str(path / "learn" / "seed-1" / "model.json")
    assert (path / "learn" / "seed-1" / "model.json").exists()
    md = (path / "table2.md").read_text()
    assert "| P0 |" in md and "587 / 256 / 146" in md
    assert (path / "tables.md").read_text() == "\n".join(
        (path / f"{t}.md").read_text() for t in (*TABLES, "shares")
    )
    assert "| Ceiling |" in md.splitlines()[2] or " Ceiling " in md
    shares = json.loads((path / "shares.json").read_text())
    assert set(shares) == set(TABLES) and set(shares["table2"]) == {"P0", "P1", "P2", "P3",
                                                                    "P0-P3"}
    t5 = (path / "table5.md").read_text()
    assert t5.startswith("### Table 5: generalisation, the third arena")
    assert "| number of actions in contact |" in t5 and "| – | – |" in t5
    assert "Actions in contact R / F / L" in (path / "table3.md").read_text()
    t5json = json.loads((path / "table5.json").read_text())
    assert [t5json["steps"]["ours"][p]["n"] for p in ("fixed", "learned")] == [4, 4]
    assert json.loads((path / "summary.json").read_text()) == summary.to_json()
    assert json.loads((path / "summary.json").read_text())["learning"]["0"]["actions"] == 300


def test_written_tables_are_the_episodes_tables(compared):
    c, path, summary = compared
    saved = json.loads((path / "episodes.json").read_text())
    episodes = [EpisodeResult.from_json(e) for e in saved]
    assert [e.to_json() for e in episodes] == saved
    assert {
        (e.spec.seed, e.spec.policy, e.spec.sequence_name, e.spec.heading_deg) for e in episodes
    } == {
        (s.seed, s.policy, s.sequence_name, s.heading_deg)
        for seed in (0, 1)
        for s in episode_specs(c, seed, "m")
    }
    tables = compare_tables(episodes, list(c.test.sequences))
    assert tables == summary.tables
    for name in TABLES:
        rows = getattr(tables, name)
        assert json.loads((path / f"{name}.json").read_text()) == {
            k: r.to_json() for k, r in rows.items()
        }


def test_tables_agree_with_the_episodes(compared):
    _, path, summary = compared
    episodes = json.loads((path / "episodes.json").read_text())
    t2 = summary.tables.table2
    for seq, row in t2.items():
        means = {}
        for pol, cell in row.ours.items():
            vals = [
                e["actions"] for e in episodes if e["sequence_name"] == seq and e["policy"] == pol
            ]
            assert sorted(cell.values) == sorted(vals) and cell.n == 2
            assert cell.mean == pytest.approx(sum(vals) / len(vals))
            assert cell.unfinished == sum(
                not e["finished"]
                for e in episodes
                if e["sequence_name"] == seq and e["policy"] == pol
            )
            means[pol] = cell.mean
        imp = improvement(means)
        for pol in means:
            assert row.ours[pol].improvement == pytest.approx(imp[pol])
        assert max(means, key=means.get) in [p for p, v in imp.items() if v == 0.0]


def test_compare_cli_with_a_model_and_bad_arguments(compared, tmp_path, default_config_path):
    c, path, _ = compared
    model = path / "learn" / "seed-0"
    runner = CliRunner()
    args = [
        "compare",
        "-c",
        str(default_config_path),
        "--model",
        str(model),
        "--seeds",
        "1",
        "--jobs",
        "1",
        "--no-figures",  # the figures: the fixture's run
        "--set",
        "test.max_actions=50",
        "--set",
        "test.headings_deg=[0]",
        "--out",
        str(tmp_path / "m"),
    ]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    # 4 policies x 4 sequences, fixed, learned, ceiling x 1 heading x 2 arenas
    assert "Table 2" in res.stdout and "compare done: 22 episodes" in res.stdout
    assert "Table 5: generalisation" in res.stdout and "in contact" in res.stdout
    assert not (tmp_path / "m" / "learn").exists() and not list((tmp_path / "m").glob("*.png"))
    res = runner.invoke(app, [*args[:-1], str(tmp_path / "d"), "--set", "behaviours.forward_m=0.3"])
    assert res.exit_code == 2 and isinstance(res.exception, SystemExit)
    assert res.stderr == (
        f"error: {model / 'model.json'}: learned with a different config "
        "(section behaviours differs from this config); rerun with "
        f"--config {model / 'config.yaml'}\n"
    )
    assert not (tmp_path / "d").exists()
    res = runner.invoke(
        app,
        ["compare", "--seeds", "0", "-c", str(default_config_path), "--out", str(tmp_path / "z")],
    )
    assert res.exit_code == 2 and "--seeds" in res.stderr
    res = runner.invoke(
        app,
        [
            "compare",
            "--model",
            str(tmp_path / "nope"),
            "-c",
            str(default_config_path),
            "--out",
            str(tmp_path / "y"),
        ],
    )
    assert res.exit_code == 2 and "not found" in res.stderr
    res = runner.invoke(app, [*args[:-1], str(tmp_path / "x"), "--set", "test.third_arena=nope"])
    assert res.exit_code == 2 and isinstance(res.exception, SystemExit)
    assert "nope" in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert not (tmp_path / "x").exists()


def test_episode_specs_run_table4s_protocol_in_the_third_arena(default_config_path):
    c = load_config(default_config_path, ["test.headings_deg=[0,90,270]"])
    specs = episode_specs(c, 7, "m")
    t5 = [s for s in specs if s.sequence_name == "table5"]
    t4 = [s for s in specs if s.sequence_name == "table4"]
    assert [(s.policy, s.heading_deg) for s in t5] == [
        (p, h) for p in ("fixed", "learned", "ceiling") for h in (0.0, 90.0, 270.0)]
    assert {(s.arena, s.sequence, s.seed, s.max_actions) for s in t5} == {
        ("third_arena", (1, 2, 3), 7, c.test.max_actions)}
    assert {s.model for s in t5 if s.policy == "learned"} == {"m"}
    assert {s.model for s in t5 if s.policy == "fixed"} == {None}
    assert {s.model for s in specs if s.policy == "ceiling"} == {c.ceiling.table}
    assert len(t4) == len(t5) and {s.arena for s in t4} == {"second_arena"}
    off = load_config(default_config_path, ["test.third_arena=null", "ceiling.table=null"])
    specs_off = episode_specs(off, 7, "m")
    assert not any(s.sequence_name == "table5" for s in specs_off)
    assert len(specs_off) == 3 * 4 + 2 * 10


def test_compare_writes_the_learning_diagnostics_per_seed(compared):
    _, path, summary = compared
    rows = json.loads((path / "learning.json").read_text())
    assert list(rows) == ["0", "1"]
    for seed in (0, 1):
        s = summary.learning[seed].summary
        d = s.diagnostics
        row = rows[str(seed)]
        assert row["targets_found"] == s.targets_found and row["actions"] == 300
        # 300 actions: one block, its in-contact rate is the curves' collided fraction
        assert len(d.blocks) == 1 and d.blocks[0].actions == 300
        assert row["in_contact_rate_last_block"] == d.blocks[0].in_contact_actions / 300
        assert row["final_mean_sigma"] == d.blocks[0].mean_sigma
        assert row["patterns"] == s.patterns == d.patterns
        model = json.loads((path / "learn" / f"seed-{seed}" / "model.json").read_text())
        uses = [p["count"] for p in model["patterns"]]
        assert row["patterns_rare"] == sum(u < 20 for u in uses) and sum(uses) == 300
        assert row["median_k_sum"] == d.k_sum.median
    csv_lines = (path / "learning.csv").read_text().splitlines()
    assert csv_lines[0].startswith("seed,actions,targets_found") and len(csv_lines) == 3
    md = (path / "learning.md").read_text()
    assert md.count("\n| 0 | 300 |") == 1 and md.count("\n| 1 | 300 |") == 1
    learn_summary = json.loads((path / "learn" / "seed-0" / "summary.json").read_text())
    assert "diagnostics.png" in learn_summary["figures"]
    assert learn_summary["diagnostics"]["patterns"] == rows["0"]["patterns"]


def test_the_oracle_is_searched_in_each_heading_tables_arena(tmp_path, repo):
    from cnnav.modelfile import load_ceiling

    c = load_config(repo / "configs" / "default.yaml", [
        f"output_dir={tmp_path}", "learning.max_actions=200", "test.max_actions=40",
        "test.headings_deg=[0]", "ceiling.generations=1", "ceiling.popsize=4",
        "ceiling.search_seeds=1", "ceiling.select_seeds=1", "ceiling.max_actions=40"])
    path, summary = run_compare(c, seeds=1, jobs=1, out=tmp_path / "o", figures=False,
                                oracle=True)
    for table, arena in (("table4", "second_arena"), ("table5", "third_arena")):
        t = load_ceiling(path / "oracle" / table / "ceiling.json")
        assert t.search["protocol"] == "headings" and t.search["arena"] == arena
        assert t.search["search_seeds"] == [100]  # validation seeds, not the compare's 0
        assert "oracle" in getattr(summary.tables, table)["steps"].ours
        assert "oracle" in summary.shares[table]["steps"]
    assert not any("oracle" in r.ours for r in summary.tables.table2.values())
    oracle_eps = [e for e in json.loads((path / "episodes.json").read_text())
                  if e["policy"] == "oracle"]
    assert {(e["sequence_name"], e["model"]) for e in oracle_eps} == {
        (t, str(path / "oracle" / t / "ceiling.json")) for t in ("table4", "table5")}
    assert "vs oracle" in (path / "shares.md").read_text()
