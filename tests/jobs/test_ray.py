"""``--executor ray`` on a real local Ray: the same task functions give the same results as
in this process (``inline``; the local process pool gives those too: test_sweep_signals.py),
for a sweep and for compare; without ray, a clear error. Ray starts once for the module."""

import importlib.util
import json
import sys
from dataclasses import replace

import pytest

from cnnav.errors import CnnavError
from cnnav.jobs.compare import run_compare
from cnnav.jobs.executor import RAY_MISSING, make_executor
from cnnav.jobs.report import episode_order
from cnnav.jobs.sweep import build_plan, read_task, run_sweep, task_path
from cnnav.jobs.test import EpisodeResult
from cnnav.modelfile import load_model

pytestmark = pytest.mark.slow  # started first (see tests/conftest.py)

# find_spec, not importorskip: importing Ray (and requests, urllib3, grpc's stubs: 0.25 s) at
# collection would cost every xdist worker that time; the fixture imports it
if importlib.util.find_spec("ray") is None:
    pytest.skip("needs the ray extra: pip install 'cnnav[ray]'", allow_module_level=True)

SETS = [
    "learning.max_actions=200",
    "test.max_actions=40",
    "test.headings_deg=[0]",
    "test.sequences={P0: [1, 2, 3], P1: [4, 5, 6]}",
    "test.third_arena=null",  # the executors, not the tables, are tested here
    "ceiling.table=null",
]


@pytest.fixture(scope="module")
def local_ray():
    """One local Ray for the module (the executors find it initialised and leave it up)."""
    import ray

    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def inline_sweep(tmp_path_factory, default_config_path):
    """1 cell x 2 seeds in this process (tables only: the executors are tested here)."""
    tmp = tmp_path_factory.mktemp("inline")
    plan = build_plan(
        [("learning.sigma0", (1.0,))],
        config=default_config_path,
        sets=[f"output_dir={tmp}", *SETS],
        seeds=2,
    )
    path, summary = run_sweep(plan, out=tmp / "run", executor="inline", figures=False)
    return plan, path, summary


def test_a_sweep_on_ray_equals_the_sweep_here(local_ray, inline_sweep, tmp_path):
    plan, here, s_here = inline_sweep
    on_ray, s_ray = run_sweep(plan, out=tmp_path / "ray", executor="ray", figures=False)
    assert s_ray.tasks_done == s_here.tasks_done == 2
    for key in plan.tasks():
        a, b = read_task(task_path(on_ray, *key)), read_task(task_path(here, *key))
        assert a.without_timing() == b.without_timing()
        assert a.learn.actions == 200 and a.model.patterns  # the model's content came back
    assert [r.to_json() for r in s_ray.rows] == [r.to_json() for r in s_here.rows]
    assert json.loads((on_ray / "manifest.json").read_text())["executor"] == "ray"


def test_compare_on_ray_gives_the_sweep_tasks_computed_here(local_ray, inline_sweep, tmp_path):
    """compare and sweep run the same tasks: compare on Ray learns the models and drives the
    episodes that the sweep's tasks computed in this process (no figures: they are the
    executor's business nowhere)."""
    plan, here, _ = inline_sweep
    cell = plan.cells[0].id
    path, summary = run_compare(plan.configs[cell], seeds=1, out=tmp_path / "ray", executor="ray",
                                figures=False)
    assert summary.episodes == 3 * 2 + 2 and summary.interrupted is None  # + Table 4
    assert json.loads((path / "manifest.json").read_text())["executor"] == "ray"
    episodes = [
        EpisodeResult.from_json(e) for e in json.loads((path / "episodes.json").read_text())
    ]
    for seed in plan.seeds[:1]:
        task = read_task(task_path(here, cell, seed))
        # the parent wrote the learning run from the model content the Ray task returned
        assert load_model(path / "learn" / f"seed-{seed}" / "model.json") == task.model
        ours = sorted(
            (
                replace(e.without_timing(), spec=replace(e.spec, model=None))
                for e in episodes
                if e.spec.seed == seed
            ),
            key=episode_order,
        )
        theirs = sorted(
            (replace(e.without_timing(), spec=replace(e.spec, model=None)) for e in task.episodes),
            key=episode_order,
        )
        assert ours == theirs
    with pytest.raises(CnnavError, match="--logs: not with --executor ray"):
        run_compare(plan.configs[cell], seeds=1, out=tmp_path / "x", executor="ray", log=True)


def test_without_ray_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now fails
    with pytest.raises(CnnavError) as exc:
        make_executor("ray", 2)
    assert exc.value.problems == [RAY_MISSING]
    assert RAY_MISSING == "--executor ray needs the ray extra: pip install 'cnnav[ray]'"


def test_generalise_on_ray_equals_generalise_here(local_ray, tmp_path, default_config_path):
    from cnnav.config import load_config
    from cnnav.jobs.generalise import run_generalise

    c = load_config(default_config_path, [f"output_dir={tmp_path}", "learning.max_actions=200",
                                          "test.max_actions=40", "test.headings_deg=[0]",
                                          "ceiling.table=null"])
    runs = {ex: run_generalise(c, family="validation", seeds=1, arenas=2,
                               out=tmp_path / ex, executor=ex, figures=False)[1]
            for ex in ("inline", "ray")}
    assert runs["ray"].tasks_done == runs["inline"].tasks_done == 2 * 3
    assert runs["ray"].rows == runs["inline"].rows
    assert json.loads((tmp_path / "ray" / "manifest.json").read_text())["executor"] == "ray"
