"""The deep-RL baselines: budget, seeding, snapshots, hyperparameters in the run, episodes
(deterministic and sampled), the train command and the missing extra."""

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
from cnnav.evaluation import SB3_BASELINES, curve_steps  # noqa: E402
from cnnav.jobs.test import EpisodeSpec  # noqa: E402
from cnnav.rl.baseline import (  # noqa: E402
    VARIANTS,
    baseline_episode,
    budget,
    check_baselines,
    evaluation_columns,
    load_sb3,
    parse_column,
    train_baseline,
)

pytestmark = pytest.mark.slow  # torch and SB3 training: started first (tests/conftest.py)

#: tiny SAC and PPO: SAC learns from its 50th action on 32-transition batches, PPO's
#: rollouts are 64 actions
TINY = ["baseline.ppo.n_steps=64", "baseline.ppo.batch_size=32", "baseline.ppo.n_epochs=2",
        "baseline.sac.learning_starts=50", "baseline.sac.batch_size=32"]


def tiny(seed: int = 0, *extra: str) -> ExperimentConfig:
    return load_config(None, [*TINY, f"seed={seed}", *extra])


@pytest.fixture(scope="module")
def sac():
    return train_baseline(tiny(0), "sac", steps=160, window=40, snapshots=(80,))


@pytest.fixture(scope="module")
def ppo():
    return train_baseline(tiny(0), "ppo", steps=200, window=50)


def params(algo: str, model_zip: bytes) -> list[np.ndarray]:
    return [p.detach().numpy().copy() for p in load_sb3(algo, model_zip).policy.parameters()]


def test_budget_is_the_motor_maps_unless_set():
    assert budget(ExperimentConfig()) == ExperimentConfig().learning.max_actions == 15000
    assert budget(load_config(None, ["baseline.steps=150000"])) == 150000
    assert budget(load_config(None, ["baseline.steps=150000"]), steps=300) == 300
    with pytest.raises(CnnavError, match="--steps: must be at least 1"):
        budget(ExperimentConfig(), steps=0)


def test_training_takes_exactly_the_budget_and_records_curves(ppo, sac):
    assert ppo.actions == 200  # not rounded up to whole rollouts (3 x 64 = 192 < 200)
    w = ppo.curves.windows
    assert [x["end"] for x in w] == [50, 100, 150, 200]
    assert sum(x["actions"] for x in w) == 200
    s = ppo.summary(tiny(0))
    assert s["budget_actions"] == 200 and s["training_wall_s"] > 0
    assert s["collisions"] == sum(x["collisions"] for x in w) > 0  # a fresh policy bumps walls
    assert sac.actions == 160 and [x["end"] for x in sac.curves.windows] == [40, 80, 120, 160]


def test_the_run_holds_the_models_own_hyperparameters():
    """What the summary says is read back from the model: a changed value shows."""
    c = tiny(0, "baseline.sac.train_freq=2", "baseline.sac.gradient_steps=3",
             "baseline.sac.tau=0.01")
    h = train_baseline(c, "sac", steps=60).summary(c)["hyperparameters"]
    assert h["train_freq"] == [2, "step"] and h["gradient_steps"] == 3 and h["tau"] == 0.01
    assert h["batch_size"] == 32 and h["learning_starts"] == 50 and h["ent_coef"] == "auto"
    assert h["buffer_size"] == 1_000_000 and h["net_arch"] == [256, 256]  # SB3's defaults


def test_the_summary_says_what_the_baseline_learns_from(ppo):
    assert ppo.summary(tiny(0))["reward"] == "task"  # the default
    assert ppo.summary(tiny(0, "baseline.reward=rf"))["reward"] == "rf"
    v = VARIANTS["sac-drf"]
    assert v.reward_of(tiny(0, "baseline.reward=rf")) == "drf"  # -drf always takes drf
    split = ppo.summary(tiny(0))["time_split_s"]
    assert set(split) == {"gradient_steps", "env_steps", "rest"}
    assert sum(split.values()) == pytest.approx(ppo.wall_s)


def test_same_seed_same_policy_other_seed_other_policy(sac):
    again = train_baseline(tiny(0), "sac", steps=160, window=40, snapshots=(80,))
    other = train_baseline(tiny(1), "sac", steps=160, window=40)
    assert again.curves == sac.curves
    for a, b in zip(params("sac", again.model_zip), params("sac", sac.model_zip), strict=True):
        np.testing.assert_array_equal(a, b)
    assert any(not np.array_equal(a, b) for a, b in
               zip(params("sac", other.model_zip), params("sac", sac.model_zip), strict=True))


def test_a_snapshot_is_the_model_after_those_actions(sac):
    """The learning curve's point at 80 actions: the policy a run of 80 actions ends with."""
    assert sorted(sac.snapshots) == [80]
    short = train_baseline(tiny(0), "sac", steps=80)
    for a, b in zip(params("sac", sac.snapshots[80]), params("sac", short.model_zip),
                    strict=True):
        np.testing.assert_array_equal(a, b)
    assert any(not np.array_equal(a, b) for a, b in
               zip(params("sac", sac.snapshots[80]), params("sac", sac.model_zip), strict=True))


def test_curve_steps_are_equal_shares_ending_at_the_budget():
    assert curve_steps(15000, 5) == (3000, 6000, 9000, 12000, 15000)
    assert curve_steps(7, 5) == (1, 3, 4, 6, 7)
    assert curve_steps(15000, 1) == () == curve_steps(15000, 0)


def test_deterministic_and_sampled_episodes_are_reproducible_and_differ(sac):
    c = tiny(3)

    def spec(policy):
        return EpisodeSpec(policy=policy, sequence_name="P0", sequence=(1, 2, 3, 4, 5, 6),
                           arena="three_rooms", seed=3, max_actions=60)

    a, traj = baseline_episode(c, spec("sac"), sac.model_zip, keep_traj=True)
    b, none = baseline_episode(c, spec("sac"), sac.model_zip)
    assert a.without_timing() == b.without_timing() and none is None
    assert a.actions == 60 and not a.finished and a.stop_reason == "max_actions"
    assert len(traj.path) == 61 and len(traj.collisions) == a.collisions
    assert a.path_length_m == pytest.approx(
        float(np.sum(np.hypot(*np.diff(np.array(traj.path), axis=0).T))))
    s1, t1 = baseline_episode(c, spec("sac-stoch"), sac.model_zip, keep_traj=True)
    s2, t2 = baseline_episode(c, spec("sac-stoch"), sac.model_zip, keep_traj=True)
    assert s1.without_timing() == s2.without_timing() and t1.path == t2.path
    assert t1.path != traj.path  # sampled actions are not the policy's mean


def test_columns_of_a_baseline():
    assert evaluation_columns(ExperimentConfig(), "sac") == ("sac", "sac-stoch")
    assert evaluation_columns(tiny(0, "baseline.evaluation=deterministic"), "ppo") == ("ppo",)
    assert evaluation_columns(tiny(0, "baseline.evaluation=stochastic"), "ppo") == (
        "ppo-stoch",)
    assert parse_column("sac-weights-stoch") == ("sac-weights", True)
    assert parse_column("sac-weights") == ("sac-weights", False)
    assert tuple(VARIANTS) == SB3_BASELINES


def test_the_weights_baseline_acts_with_three_reflex_weights():
    c = tiny(0)
    out = train_baseline(c, "ppo-weights", steps=70)
    model = load_sb3("ppo", out.model_zip)
    assert model.action_space.shape == (3,)
    assert out.summary(c)["action"] == "weights"


def test_baseline_train_command_writes_a_run(tmp_path):
    out = tmp_path / "run"
    sets = [a for s in TINY for a in ("--set", s)]
    res = CliRunner().invoke(app, ["baseline", "train", "sac", "--steps", "70", "--seed", "2",
                                   "--out", str(out), "-q", *sets])
    assert res.exit_code == 0, res.output
    assert "sac trained: 70 actions" in res.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seed"] == 2 and summary["actions"] == 70 and summary["training_wall_s"] > 0
    assert summary["algorithm"] == "sac" and summary["hyperparameters"]["batch_size"] == 32
    assert json.loads((out / "manifest.json").read_text())["status"] == "complete"
    assert (out / "curves.png").read_bytes()[:4] == b"\x89PNG"
    assert (out / "model.zip").read_bytes()[:2] == b"PK"
    assert json.loads((out / "curves.json").read_text())["windows"][-1]["end"] == 70
    again = CliRunner().invoke(app, ["baseline", "train", "ppo", "--out", str(out), "-q"])
    assert again.exit_code == 2 and "exists and is not empty" in again.output


@pytest.mark.parametrize("argv, message", [
    (["baseline", "train", "dqn"], "baseline: dqn: choose sac, sac-drf,"),
    (["baseline", "train", "learned-task"], "baseline: learned-task: choose sac,"),
    (["compare", "--baselines", "ppo,a2c"], "--baselines: a2c: choose learned-task, sac,"),
    (["baseline", "train", "ppo", "--steps", "0"], "--steps: must be at least 1 (got 0)"),
    (["compare", "--baselines", "learned-task", "--model", "x"],
     "--baselines learned-task: not with --model"),
])
def test_bad_baseline_arguments(argv, message, tmp_path):
    res = CliRunner().invoke(app, [*argv, "--set", f"output_dir={tmp_path}"]
                             if argv[0] == "compare" else argv)
    assert res.exit_code == 2 and message in res.output, res.output
    assert "Traceback" not in res.output
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("argv", [["compare", "--baselines", "sac", "--seeds", "1"],
                                  ["baseline", "train", "ppo"]])
def test_without_the_rl_extra_one_line_names_it(argv, tmp_path, monkeypatch):
    """As if stable_baselines3 could not be found (``sys.modules[...] = None``: find_spec
    gives None, an import raises)."""
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)
    res = CliRunner().invoke(app, [*argv, "--set", f"output_dir={tmp_path}"])
    assert res.exit_code == 2 and isinstance(res.exception, SystemExit)
    assert res.stderr.strip().splitlines() == [
        "error: the deep-RL baselines need the rl extra: pip install 'cnnav[rl]'"]
    assert not any(tmp_path.iterdir())  # no run directory was started


def test_check_baselines_dedups_and_the_motor_map_needs_no_extra(monkeypatch):
    assert check_baselines(["ppo", "ppo"]) == ("ppo",)
    assert check_baselines([]) == ()
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)
    assert check_baselines(["learned-task"]) == ("learned-task",)
    with pytest.raises(CnnavError, match="need the rl extra"):
        check_baselines(["learned-task", "sac"])


def test_bench_sac_is_an_ab_pair_of_sb3s_train_freq_and_the_configs():
    from cnnav.bench import bench_sac

    cfg = tiny(0, "learning.max_actions=150", "baseline.sac.train_freq=2")
    rows = {r.key: r for r in bench_sac(cfg)}
    for key, updates in (("sac_tf1_g1", 100), ("sac_tf2_g1", 50)):  # (150 - 50) / train_freq
        assert f"{updates:,} gradient steps" in rows[f"{key}_gradient_s"].label
        parts = sum(rows[f"{key}_{p}_s"].value for p in ("gradient", "env", "rest"))
        assert parts == pytest.approx(rows[f"{key}_s"].value)
        assert rows[f"{key}_env_s"].value > 0 and rows[f"{key}_gradient_s"].value > 0
        assert rows[f"{key}_s"].target == "<= 120"
    same = tiny(0, "learning.max_actions=120", "baseline.sac.train_freq=1")
    assert {r.key for r in bench_sac(same)} == {k for k in rows if k.startswith("sac_tf1_g1")}
