"""``--executor ray`` on a real local Ray: the same task functions give the same results as
the local process pool, for a sweep and for compare; without ray, a clear error."""

import json
import sys

import pytest

from cnnav.config import load_config
from cnnav.errors import CnnavError
from cnnav.jobs.compare import run_compare
from cnnav.jobs.executor import RAY_MISSING, make_executor
from cnnav.jobs.sweep import build_plan, read_task, run_sweep, task_path

ray = pytest.importorskip("ray")

SETS = ["learning.max_actions=200", "test.max_actions=40", "test.headings_deg=[0]",
        "test.sequences={P0: [1, 2, 3], P1: [4, 5, 6]}"]


@pytest.fixture(scope="module")
def local_ray():
    """One local Ray for the module (the executors find it initialised and leave it up)."""
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_a_sweep_on_ray_equals_the_local_pool(local_ray, tmp_path, default_config_path):
    plan = build_plan([("learning.sigma0", (1.0,))], config=default_config_path,
                      sets=[f"output_dir={tmp_path}", *SETS], seeds=2)
    on_ray, s_ray = run_sweep(plan, out=tmp_path / "ray", executor="ray")
    local, s_local = run_sweep(plan, out=tmp_path / "local", executor="local", jobs=2)
    assert s_ray.tasks_done == s_local.tasks_done == 2
    for key in plan.tasks():
        a, b = read_task(task_path(on_ray, *key)), read_task(task_path(local, *key))
        assert a.without_timing() == b.without_timing()
        assert a.learn.actions == 200 and a.model.patterns  # the model's content came back
    assert [r.to_json() for r in s_ray.rows] == [r.to_json() for r in s_local.rows]
    assert json.loads((on_ray / "manifest.json").read_text())["executor"] == "ray"


def test_compare_on_ray_equals_the_local_pool(local_ray, tmp_path, default_config_path):
    c = load_config(default_config_path, [f"output_dir={tmp_path}", *SETS])
    p_ray, on_ray = run_compare(c, seeds=1, out=tmp_path / "ray", executor="ray")
    p_local, local = run_compare(c, seeds=1, jobs=2, out=tmp_path / "local")
    assert on_ray.tables == local.tables and on_ray.episodes == local.episodes == 3 * 2 + 2
    for name in ("table2.json", "table3.json", "table4.json"):
        assert (p_ray / name).read_text() == (p_local / name).read_text()
    # the parent wrote the learning run from the model the Ray task returned
    assert (p_ray / "learn" / "seed-0" / "model.json").read_text() == (
        p_local / "learn" / "seed-0" / "model.json").read_text()
    with pytest.raises(CnnavError, match="--logs: not with --executor ray"):
        run_compare(c, seeds=1, out=tmp_path / "x", executor="ray", log=True)


def test_without_ray_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now fails
    with pytest.raises(CnnavError) as exc:
        make_executor("ray", 2)
    assert exc.value.problems == [RAY_MISSING]
    assert RAY_MISSING == "--executor ray needs the ray extra: pip install 'cnnav[ray]'"
