"""The PPO baseline: budget, seeding, episodes, the train command and the missing extra."""

from __future__ import annotations

import importlib.util
import json
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

# find_spec, not importorskip: importing SB3 (and torch, 1.5 s) at collection would cost every
# xdist worker that time; the tests import it when they run
if importlib.util.find_spec("stable_baselines3") is None:
    pytest.skip("needs the rl extra: pip install 'cnnav[rl]'", allow_module_level=True)

from cnnav.cli import app  # noqa: E402
from cnnav.config import ExperimentConfig, load_config  # noqa: E402
from cnnav.errors import CnnavError  # noqa: E402
from cnnav.jobs.test import EpisodeSpec  # noqa: E402
from cnnav.rl.baseline import budget, check_baselines, load_ppo, ppo_episode, train_ppo  # noqa: E402

pytestmark = pytest.mark.slow  # torch and PPO training: started first (tests/conftest.py)

#: a tiny PPO: two rollouts of 64 actions
TINY = ["baseline.n_steps=64", "baseline.batch_size=32", "baseline.n_epochs=2"]


def tiny(seed: int = 0, *extra: str) -> ExperimentConfig:
    return load_config(None, [*TINY, f"seed={seed}", *extra])


@pytest.fixture(scope="module")
def trained():
    return train_ppo(tiny(0), steps=200, window=50)


def params(model_zip: bytes) -> list[np.ndarray]:
    return [p.detach().numpy().copy() for p in load_ppo(model_zip).policy.parameters()]


def test_budget_is_the_motor_maps_unless_set():
    assert budget(ExperimentConfig()) == ExperimentConfig().learning.max_actions == 15000
    assert budget(load_config(None, ["baseline.steps=150000"])) == 150000
    assert budget(load_config(None, ["baseline.steps=150000"]), steps=300) == 300
    with pytest.raises(CnnavError, match="--steps: must be at least 1"):
        budget(ExperimentConfig(), steps=0)


def test_training_takes_exactly_the_budget_and_records_curves(trained):
    assert trained.actions == 200  # not rounded up to whole rollouts (3 x 64 = 192 < 200)
    w = trained.curves.windows
    assert [x["end"] for x in w] == [50, 100, 150, 200]
    assert sum(x["actions"] for x in w) == 200
    s = trained.summary(tiny(0))
    assert s["budget_actions"] == 200 and s["training_wall_s"] > 0
    assert s["collisions"] == sum(x["collisions"] for x in w) > 0  # a fresh policy bumps walls


def test_same_seed_same_policy_other_seed_other_policy(trained):
    again = train_ppo(tiny(0), steps=200, window=50)
    other = train_ppo(tiny(1), steps=200, window=50)
    assert again.curves == trained.curves
    for a, b in zip(params(again.model_zip), params(trained.model_zip), strict=True):
        np.testing.assert_array_equal(a, b)
    assert any(not np.array_equal(a, b) for a, b in
               zip(params(other.model_zip), params(trained.model_zip), strict=True))


def test_a_ppo_episode_is_an_episode_result_and_is_reproducible(trained):
    spec = EpisodeSpec(policy="ppo", sequence_name="P0", sequence=(1, 2, 3, 4, 5, 6),
                       arena="three_rooms", seed=3, max_actions=80)
    a, traj = ppo_episode(tiny(3), spec, trained.model_zip, keep_traj=True)
    b, none = ppo_episode(tiny(3), spec, trained.model_zip)
    assert a.without_timing() == b.without_timing() and none is None
    assert a.actions == 80 and not a.finished and a.stop_reason == "max_actions"
    assert len(traj.path) == 81 and len(traj.collisions) == a.collisions
    assert a.contact_actions >= a.collisions
    assert a.path_length_m == pytest.approx(
        float(np.sum(np.hypot(*np.diff(np.array(traj.path), axis=0).T))))


def test_baseline_train_command_writes_a_run(tmp_path):
    out = tmp_path / "run"
    sets = [a for s in TINY for a in ("--set", s)]
    res = CliRunner().invoke(app, ["baseline", "train", "ppo", "--steps", "130", "--seed", "2",
                                   "--out", str(out), "-q", *sets])
    assert res.exit_code == 0, res.output
    assert "ppo trained: 130 actions" in res.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seed"] == 2 and summary["actions"] == 130 and summary["training_wall_s"] > 0
    assert json.loads((out / "manifest.json").read_text())["status"] == "complete"
    assert (out / "curves.png").read_bytes()[:4] == b"\x89PNG"
    assert (out / "model.zip").read_bytes()[:2] == b"PK"
    assert json.loads((out / "curves.json").read_text())["windows"][-1]["end"] == 130
    again = CliRunner().invoke(app, ["baseline", "train", "ppo", "--out", str(out), "-q"])
    assert again.exit_code == 2 and "exists and is not empty" in again.output


@pytest.mark.parametrize("argv, message", [
    (["baseline", "train", "dqn"], "--baselines: dqn: choose ppo"),
    (["compare", "--baselines", "ppo,a2c"], "--baselines: a2c: choose ppo"),
    (["baseline", "train", "ppo", "--steps", "0"], "--steps: must be at least 1 (got 0)"),
])
def test_bad_baseline_arguments(argv, message, tmp_path):
    res = CliRunner().invoke(app, [*argv, "--set", f"output_dir={tmp_path}"]
                             if argv[0] == "compare" else argv)
    assert res.exit_code == 2 and message in res.output
    assert "Traceback" not in res.output


@pytest.mark.parametrize("argv", [["compare", "--baselines", "ppo", "--seeds", "1"],
                                  ["baseline", "train", "ppo"]])
def test_without_the_rl_extra_one_line_names_it(argv, tmp_path, monkeypatch):
    """As if stable_baselines3 could not be found (``sys.modules[...] = None``: find_spec
    gives None, an import raises)."""
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)
    res = CliRunner().invoke(app, [*argv, "--set", f"output_dir={tmp_path}"])
    assert res.exit_code == 2 and isinstance(res.exception, SystemExit)
    assert res.stderr.strip().splitlines() == [
        "error: the PPO baseline needs the rl extra: pip install 'cnnav[rl]'"]
    assert not any(tmp_path.iterdir())  # no run directory was started


def test_check_baselines_dedups_and_accepts_none():
    assert check_baselines(["ppo", "ppo"]) == ("ppo",)
    assert check_baselines([]) == ()
