"""``cnnav sweep``: the plan, the task files, the per-cell and cross-cell tables, resume."""

import json
import math

import pytest
from typer.testing import CliRunner

from cnnav.cli import app
from cnnav.errors import CnnavError, ConfigError
from cnnav.evaluation import Stat, stat
from cnnav.jobs.compare import episode_specs
from cnnav.jobs.report import compare_tables
from cnnav.jobs.sweep import (
    METRICS,
    build_plan,
    cell_id,
    check_same_plan,
    load_plan,
    parse_grid_option,
    plan_from_file,
    read_task,
    run_sweep,
    task_path,
    wholly_better,
)

#: the heading tables' sequence names (Tables 4 and 5)
HEADINGS = ("table4", "table5")
TINY = [
    "learning.max_actions=150",
    "test.max_actions=30",
    "test.headings_deg=[0]",
    "test.sequences={P0: [1, 2, 3], P1: [4, 5, 6]}",
]


def tiny_plan(tmp, repo, seeds=2, **kw):
    return build_plan(
        [("learning.sigma0", (1.0, 0.3))],
        config=repo / "configs" / "default.yaml",
        sets=[f"output_dir={tmp}", *TINY],
        seeds=seeds,
        **kw,
    )


@pytest.fixture(scope="module")
def swept(tmp_path_factory, repo):
    tmp = tmp_path_factory.mktemp("sweep")
    plan = tiny_plan(tmp, repo)
    path, summary = run_sweep(plan, out=tmp / "run", executor="inline")
    return plan, path, summary


def test_the_grid_is_the_product_of_its_values_first_cell_baseline(repo, tmp_path):
    plan = build_plan(
        [
            parse_grid_option("learning.sigma0=0.3,1.0"),
            parse_grid_option("test.headings_deg=[0,180],[90]"),
        ],
        config=repo / "configs" / "default.yaml",
        seeds=3,
    )
    assert [c.label for c in plan.cells] == [
        "learning.sigma0=0.3,test.headings_deg=[0,180]",
        "learning.sigma0=0.3,test.headings_deg=[90]",
        "learning.sigma0=1.0,test.headings_deg=[0,180]",
        "learning.sigma0=1.0,test.headings_deg=[90]",
    ]
    assert plan.baseline == plan.cells[0].id and plan.seeds == (0, 1, 2)
    cfg = plan.configs[plan.cells[1].id]
    assert cfg.learning.sigma0 == 0.3 and list(cfg.test.headings_deg) == [90]
    ids = [c.id for c in plan.cells]
    assert len(set(ids)) == 4 and all("/" not in i and "[" not in i and "," not in i for i in ids)
    assert (
        cell_id("learning.sigma0=0.3,learning.lam=0.99") == "learning.sigma0=0.3+learning.lam=0.99"
    )
    assert len(plan.tasks()) == 12


def test_an_explicit_baseline_and_errors_name_the_grid(repo, tmp_path):
    base = repo / "configs" / "default.yaml"
    plan = build_plan(
        [("learning.lam", (0.99, 0.995))], config=base, seeds=1, baseline={"learning.lam": 0.995}
    )
    assert plan.baseline == plan.cells[1].id
    with pytest.raises(ConfigError) as exc:
        build_plan([("learning.sigma0", (1.0, -1.0))], config=base)
    assert exc.value.problems == [
        "--grid: learning.sigma0: Input should be greater than 0 (got -1.0)"
    ]
    with pytest.raises(ConfigError, match="not a cell of the grid"):
        build_plan([("learning.lam", (0.99,))], config=base, baseline={"learning.lam": 0.5})
    with pytest.raises(CnnavError, match="--metric"):
        build_plan([("learning.lam", (0.99,))], config=base, metric="speed")


def test_sweep_file_errors_are_one_line_per_problem_exit_2(tmp_path, repo):
    bad = tmp_path / "s.yaml"
    bad.write_text("grid: {learning.sigma0: []}\nseeds: 0\nmetric: speed\ncolour: red\n")
    res = CliRunner().invoke(app, ["sweep", str(bad)])
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.startswith("error:")]
    assert sorted(lines) == sorted(
        [
            f"error: {bad}: grid: learning.sigma0: needs at least one value",
            f"error: {bad}: seeds: Input should be greater than or equal to 1 (got 0)",
            f"error: {bad}: metric: {'speed'!r}: choose {', '.join(METRICS)}",
            f"error: {bad}: colour: unknown key",
        ]
    )
    wrong = tmp_path / "w.yaml"
    wrong.write_text(f"config: {repo}/configs/default.yaml\ngrid: {{learning.sigmaX: [1]}}\n")
    res = CliRunner().invoke(app, ["sweep", str(wrong)])
    assert (
        res.exit_code == 2 and f"error: {wrong}: grid: learning.sigmaX: unknown key" in res.output
    )
    broken = tmp_path / "b.yaml"  # read as a config file is: one line, where it broke
    broken.write_text("grid: [1, 2\n")
    res = CliRunner().invoke(app, ["sweep", str(broken)])
    assert res.exit_code == 2 and res.stderr.splitlines() == [
        f"error: {broken}: line 2, column 1: YAML syntax error: expected ',' or ']', but got "
        "'<stream end>'"
    ]


def test_the_shipped_example_sweep_file_is_valid(repo):
    plan = plan_from_file(repo / "configs" / "sweeps" / "example.yaml")
    assert len(plan.cells) == 4 and len(plan.seeds) == 5
    assert plan.baseline == plan.cells[0].id
    assert plan.configs[plan.cells[0].id].learning.max_actions == 5000


def test_grid_option_values_keep_bracketed_commas():
    assert parse_grid_option("test.headings_deg=[0,180],[90]") == (
        "test.headings_deg",
        ([0, 180], [90]),
    )
    assert parse_grid_option("learning.lam=0.99, 0.995") == ("learning.lam", (0.99, 0.995))
    with pytest.raises(ConfigError):
        parse_grid_option("learning.lam")


def test_every_task_file_holds_the_learn_summary_model_and_compare_episodes(swept):
    plan, path, summary = swept
    assert summary.tasks_done == summary.tasks_total == 4 and summary.interrupted is None
    assert json.loads((path / "manifest.json").read_text())["status"] == "complete"
    for c in plan.cells:
        cfg = plan.configs[c.id]
        for seed in plan.seeds:
            t = read_task(task_path(path, c.id, seed))
            assert t.cell == c.id and t.seed == seed and t.learn.actions == 150
            assert sum(p.count for p in t.model.patterns) == 150
            ref = f"tasks/{c.id}/seed-{seed}.json"
            assert [e.spec for e in t.episodes] == episode_specs(
                cfg.model_copy(update={"seed": seed}), seed, ref
            )


def test_cell_tables_are_compares_tables_of_its_tasks(swept):
    plan, path, _ = swept
    for c in plan.cells:
        eps = [e for s in plan.seeds for e in read_task(task_path(path, c.id, s)).episodes]
        tables = compare_tables(eps, list(plan.configs[c.id].test.sequences))
        for name in ("table2", "table3", "table4", "table5"):
            assert json.loads((path / "cells" / c.id / f"{name}.json").read_text()) == {
                k: r.to_json() for k, r in getattr(tables, name).items()
            }


def test_cross_cell_table_by_hand(swept):
    plan, path, summary = swept
    saved = json.loads((path / "sweep.json").read_text())
    assert saved == summary.to_json() and saved["lower_is_better"] is True
    assert saved["cells"] == {c.id: c.to_json() for c in plan.cells}
    for row in saved["rows"]:
        tasks = [read_task(task_path(path, row["cell"], s)) for s in plan.seeds]
        l2 = [
            sum(
                e.actions
                for e in t.episodes
                if e.spec.policy == "learned" and e.spec.sequence_name not in HEADINGS
            )
            for t in tasks
        ]
        f2 = [
            sum(
                e.actions
                for e in t.episodes
                if e.spec.policy == "fixed" and e.spec.sequence_name not in HEADINGS
            )
            for t in tasks
        ]
        t4 = [
            next(
                e.actions
                for e in t.episodes
                if e.spec.policy == "learned" and e.spec.sequence_name == "table4"
            )
            for t in tasks
        ]
        t5 = [
            next(
                e.actions
                for e in t.episodes
                if e.spec.policy == "learned" and e.spec.sequence_name == "table5"
            )
            for t in tasks
        ]
        contact3 = [
            sum(
                e.contact_actions
                for e in t.episodes
                if e.spec.policy == "learned" and e.spec.sequence_name not in HEADINGS
            )
            for t in tasks
        ]
        m = row["metrics"]
        assert m["table2_learned_actions"] == stat(l2).as_dict()
        assert m["table4_learned_steps"] == stat(t4).as_dict()
        assert m["table5_learned_steps"] == stat(t5).as_dict()
        assert m["table3_learned_contact_actions"] == stat(contact3).as_dict()
        assert m["learned_fixed_ratio"]["mean"] == pytest.approx(
            sum(a / b for a, b in zip(l2, f2, strict=True)) / 2
        )
        assert m["targets_found"] == stat(t.learn.targets_found for t in tasks).as_dict()
    means = [r["metrics"]["table4_learned_steps"]["mean"] for r in saved["rows"]]
    assert means == sorted(means)
    assert [r["baseline"] for r in saved["rows"]].count(True) == 1
    md = (path / "sweep.md").read_text()
    assert "lower is better" in md and "| baseline |" in md
    assert f"sweep_{plan.metric}.png" == saved["figure"]
    assert (path / saved["figure"]).read_bytes()[:4] == b"\x89PNG"
    header = (path / "sweep.csv").read_text().splitlines()[0]
    assert header.startswith("cell,learning.sigma0,seeds,baseline,better,table4_learned_steps_mean")


def test_wholly_better_needs_disjoint_intervals():
    base = Stat(100.0, 10.0, 5.0, 3)
    assert wholly_better(Stat(90.0, 1.0, 4.0, 3), base, True)
    assert not wholly_better(Stat(90.0, 1.0, 6.0, 3), base, True)  # 96 > 95: overlap
    assert not wholly_better(Stat(90.0, 1.0, 4.0, 3), base, False)
    assert wholly_better(Stat(110.0, 1.0, 4.0, 3), base, False)
    assert not wholly_better(Stat(10.0, 0.0, 0.0, 1), base, True)  # one seed: no interval
    assert not wholly_better(Stat(math.nan, math.nan, math.nan, 0), base, True)


def test_resume_recomputes_only_missing_or_broken_tasks(swept, tmp_path):
    plan, path, summary = swept
    import shutil

    run = tmp_path / "copy"
    shutil.copytree(path, run)
    c0, c1 = plan.cells[0].id, plan.cells[1].id
    kept = task_path(run, c1, 1).read_text()
    before = {k: read_task(task_path(path, *k)).without_timing() for k in plan.tasks()}
    task_path(run, c0, 0).unlink()
    task_path(run, c1, 0).write_text('{"format": "cnnav-sweep-task", "cell": ')  # cut short
    out, again = run_sweep(None, resume=run, executor="inline")
    assert out == run and again.tasks_done == 4
    assert {k: read_task(task_path(run, *k)).without_timing() for k in plan.tasks()} == before
    assert task_path(run, c1, 1).read_text() == kept  # a finished task is not rerun
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["status"] == "complete" and len(manifest["resumed"]) == 1
    assert [r.to_json() for r in again.rows] == [r.to_json() for r in summary.rows]
    assert load_plan(run).to_json() == plan.to_json()


def test_resume_refuses_another_plan(swept, repo, tmp_path):
    plan, path, _ = swept
    other = tiny_plan(tmp_path, repo, seeds=3)
    with pytest.raises(CnnavError, match="another plan than the run's .*seeds"):
        check_same_plan(load_plan(path), other, path)
    res = CliRunner().invoke(
        app,
        [
            "sweep",
            "--resume",
            str(path),
            "--seeds",
            "3",
            "--grid",
            "learning.sigma0=1.0,0.3",
            "-c",
            str(repo / "configs" / "default.yaml"),
            *[a for s in TINY for a in ("--set", s)],
        ],
    )
    assert res.exit_code == 2 and "another plan" in res.output
    res = CliRunner().invoke(app, ["sweep", "--resume", str(path), "--seeds", "3"])
    assert res.exit_code == 2 and "alone continues the run's own plan" in res.output
    assert json.loads((path / "manifest.json").read_text())["status"] == "complete"


@pytest.mark.parametrize(
    "args, message",
    [
        (["--jobs", "0"], "error: --jobs: must be at least 1 (got 0)"),
        (["--executor", "slurm"], "error: Invalid value for '--executor': 'slurm' is not one "
         "of 'local', 'inline', 'ray'. (see root sweep -h)"),
        (["--address", "auto"], "error: --address: only with --executor ray"),
        (["--seeds", "0"], "error: --seeds: must be in 1..1,000 (got 0)"),
    ],
)
def test_bad_arguments_exit_2_and_leave_no_run(tmp_path, repo, args, message):
    out = tmp_path / "run"
    res = CliRunner().invoke(
        app,
        [
            "sweep",
            "--grid",
            "learning.lam=0.99",
            "-c",
            str(repo / "configs" / "default.yaml"),
            "--out",
            str(out),
            *args,
        ],
    )
    assert res.exit_code == 2 and message in res.output.splitlines()
    assert not out.exists()
