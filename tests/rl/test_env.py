"""The Gymnasium environment: Gymnasium's and SB3's checkers, seeding, termination,
truncation, info, rendering, registration and bad arguments."""

from __future__ import annotations

import subprocess
import sys
from importlib.metadata import entry_points

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from cnnav.config import ExperimentConfig  # noqa: E402
from cnnav.model.behaviours import behaviour_rotations, final_action  # noqa: E402
from cnnav.model.reward import reading_reward  # noqa: E402
from cnnav.rl import ENV_ID  # noqa: E402
from cnnav.rl.env import EnvArgumentError, NavArenaEnv  # noqa: E402
from cnnav.robot.geodesic import GeodesicField  # noqa: E402

#: in the default arena, the start pose sees target 4 and a steer-to-bearing driver reaches
#: it in a few actions (target 1 is behind walls)
NEAR_TARGET = 4


pytestmark = pytest.mark.slow  # torch and PPO training: started first (tests/conftest.py)


def steer(env: NavArenaEnv) -> np.ndarray:
    """An action that turns towards the active target's true bearing."""
    b = env.unwrapped._reading.target_bearing_deg
    return np.array([np.clip(b / env.config.behaviours.max_turn_deg, -1, 1)], dtype=np.float32)


def rollout(env, seed: int, n: int = 60, action_seed: int = 7):
    """Observations, rewards and infos of ``n`` seeded random actions (or until the end)."""
    actions = np.random.default_rng(action_seed).uniform(-1, 1, (n, 1)).astype(np.float32)
    obs, info = env.reset(seed=seed)
    out = [(obs, 0.0, info)]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, info))
        if term or trunc:
            break
    return out


@pytest.mark.parametrize("raw, action, pose", [(False, "rotation", False),
                                                (True, "weights", True)])
def test_passes_gymnasium_and_sb3_checkers(raw, action, pose):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    kw = {"raw_sensors": raw, "action": action, "pose": pose}
    env = NavArenaEnv(render_mode="rgb_array", **kw)
    check_env(env, skip_render_check=False)
    check_env(gymnasium.make(ENV_ID, render_mode="rgb_array", **kw).unwrapped)
    sb3_check_env(NavArenaEnv(**kw), warn=True)
    n = 6 + (len(env.config.robot.sonar.ring) + 2 if raw else 0) + (6 if pose else 0)
    assert env.observation_space.shape == (n,)
    assert env.action_space.shape == ((3,) if action == "weights" else (1,))


def test_made_by_id_is_registered():
    env = gymnasium.make(ENV_ID, sequence=[NEAR_TARGET], max_actions=9)
    assert isinstance(env.unwrapped, NavArenaEnv)
    assert env.unwrapped.sequence == (NEAR_TARGET,)
    assert env.unwrapped.max_actions == 9


def test_entry_point_and_module_id_work_in_a_fresh_interpreter():
    """The package's ``gymnasium.envs`` entry point names the function that registers, and a
    process that imports only gymnasium builds the env by ``module:id`` (gymnasium 1.x no
    longer loads plugin entry points by itself)."""
    (ep,) = [e for e in entry_points(group="gymnasium.envs") if e.name == "cnnav"]
    assert ep.value == "cnnav.rl:register_envs"
    code = ("import sys, gymnasium\n"
            "from importlib.metadata import entry_points\n"
            "[e.load()() for e in entry_points(group='gymnasium.envs') if e.name == 'cnnav']\n"
            f"assert {ENV_ID!r} in gymnasium.registry\n"
            f"env = gymnasium.make('cnnav.rl:{ENV_ID}', sequence=[4])\n"
            "obs, info = env.reset(seed=0)\n"
            "print(obs.shape, info['active_target'], 'torch' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["(6,)", "4", "False"]  # and torch was not imported


def test_same_seed_same_episode_other_seed_other_episode():
    a = rollout(NavArenaEnv(), seed=3)
    b = rollout(NavArenaEnv(), seed=3)
    c = rollout(NavArenaEnv(), seed=4)
    assert len(a) == len(b) > 10
    for (oa, ra, ia), (ob, rb, ib) in zip(a, b, strict=True):
        np.testing.assert_array_equal(oa, ob)
        assert ra == rb and ia == ib
    # sonar noise draws from the seeded generator: another seed, other observations
    assert any(not np.array_equal(oa, oc) for (oa, _, _), (oc, _, _) in zip(a, c, strict=False))


def test_reset_without_seed_continues_the_generator_and_reset_restarts_counts():
    env = NavArenaEnv()
    first = rollout(env, seed=5, n=20)
    second = rollout(env, seed=None, n=20)  # same actions, the generator moved on
    assert second[0][2]["actions"] == 0 and second[0][2]["targets_found"] == ()
    assert any(not np.array_equal(x[0], y[0]) for x, y in zip(first, second, strict=False))


def test_terminated_when_the_sequence_is_done():
    env = NavArenaEnv(sequence=[NEAR_TARGET])
    _, info = env.reset(seed=0)
    term = trunc = False
    n = 0
    while not (term or trunc) and n < 50:
        assert info["targets_found"] == () and info["active_target"] == NEAR_TARGET
        obs, r, term, trunc, info = env.step(steer(env))
        n += 1
    assert term and not trunc and n < 50
    assert info["targets_found"] == (NEAR_TARGET,)
    assert info["active_target"] is None and info["actions"] == n


def test_truncated_at_the_cap_and_the_default_cap_is_the_test_phase_cap():
    assert NavArenaEnv().max_actions == ExperimentConfig().test.max_actions
    env = NavArenaEnv(max_actions=5)  # P0: six targets, not found in five actions
    env.reset(seed=0)
    flags = [env.step(np.zeros(1, np.float32))[2:4] for _ in range(5)]
    assert flags == [(False, False)] * 4 + [(False, True)]


def test_rewards_are_rf_and_its_increase():
    cfg = ExperimentConfig()
    drf = NavArenaEnv(reward="drf")
    rf = NavArenaEnv(reward="rf")
    obs, info0 = drf.reset(seed=1)
    rf.reset(seed=1)
    assert info0["rf"] == reading_reward(0.0, drf._reading, cfg).rf
    prev = info0["rf"]
    total = 0.0
    for a in np.linspace(-1, 1, 15, dtype=np.float32):
        _, r_d, *_, info = drf.step(np.array([a]))
        _, r_f, *_, info_f = rf.step(np.array([a]))
        # the agent's rotation, or the bumper reflex's after a bump
        assert info_f["reflex"] or info_f["rotation_deg"] == float(a) * 90.0
        assert r_f == info_f["rf"] == reading_reward(info_f["rotation_deg"], rf._reading, cfg).rf
        assert r_d == pytest.approx(info["rf"] - prev)
        prev, total = info["rf"], total + r_d
    assert total == pytest.approx(prev - info0["rf"])  # DRF telescopes to RF(T) - RF(0)
    assert obs[4] == 0.0 and drf._observation(drf._reading)[4] == pytest.approx(1.0)  # O = A_F/90


def test_the_task_reward_term_by_term():
    """The default reward: 10 per target found + the geodesic progress to the target active
    when the action began [m] - 1 per contact event - 0.01 per action; its ground truth
    recomputed here from the true poses and an independent distance field."""
    env = NavArenaEnv(sequence=[NEAR_TARGET, 1])
    assert env.reward_kind == "task"
    field = GeodesicField(env.arena)
    env.reset(seed=0)
    found = bumped = 0
    for i in range(60):
        before = env._reading
        action = steer(env) if i % 7 else np.array([1.0], np.float32)  # some wall contact
        _, r, term, _, info = env.step(action)
        after = env._reading
        progress = (field.distance(after.pose.x, after.pose.y, before.target_xy) * -1
                    + field.distance(before.pose.x, before.pose.y, before.target_xy))
        assert info["progress_m"] == pytest.approx(progress, abs=1e-12)
        assert r == info["task"] == pytest.approx(
            10.0 * len(info["found_now"]) + progress - 1.0 * info["new_contact"] - 0.01,
            abs=1e-12)
        found += len(info["found_now"])
        bumped += info["new_contact"]
        if term:
            break
    assert found == 2  # both bonuses were paid
    # a find's action ends nearer the found target than it began: a positive progress too
    assert r > 10.0 - 1.0 - 0.01


def test_the_geodesic_progress_of_a_straight_drive_is_the_distance_driven():
    """In the start room, driving straight at target 4 (in sight, no wall between): each
    action's progress is its forward move, to the grid metric's 3 %."""
    env = NavArenaEnv(sequence=[NEAR_TARGET])
    env.reset(seed=0)
    env.step(steer(env))  # face it
    for _ in range(3):
        *_, info = env.step(np.zeros(1, np.float32) + steer(env))
        assert info["progress_m"] == pytest.approx(env._reading.moved_m, rel=0.03)
        assert env._reading.moved_m > 0.2


def test_the_weights_action_is_eq4_with_the_controllers_reflexes():
    cfg = ExperimentConfig()
    env = NavArenaEnv(action="weights", sequence=[NEAR_TARGET, 1])
    env.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(25):
        a = rng.uniform(-1, 1, 3).astype(np.float32)
        before, prev = env._reading, env._prev_rotation
        *_, info = env.step(a)
        if info["reflex"]:
            continue
        k = ((a.astype(np.float64) + 1) / 2).tolist()
        rot = behaviour_rotations(before, prev, cfg.behaviours, cfg.robot.sonar)
        assert info["rotation_deg"] == pytest.approx(final_action(k, rot, 90.0), abs=1e-9)
    # k_p = 1 alone: turn by the heard target phase (phonotaxis), nothing else
    env = NavArenaEnv(action="weights", sequence=[NEAR_TARGET], heading_deg=180.0)
    env.reset(seed=2)
    phase = env._reading.target_phase_deg
    *_, info = env.step(np.array([-1, -1, 1], np.float32))
    assert env._reading.turned_deg == pytest.approx(phase, abs=1.0) and phase != 0


def test_the_pose_observation_is_the_true_pose_and_target_scaled():
    env = NavArenaEnv(pose=True, sequence=[NEAR_TARGET])
    obs, info = env.reset(seed=0)
    b, t = env.arena.bounds, env._reading.target_xy
    x, y, c, s, tx, ty = obs[6:].astype(np.float64)
    assert (x + 1) / 2 * b.width + b.xmin == pytest.approx(info["pose"][0], abs=1e-5)
    assert (y + 1) / 2 * b.height + b.ymin == pytest.approx(info["pose"][1], abs=1e-5)
    assert np.degrees(np.arctan2(s, c)) == pytest.approx(info["pose"][2], abs=1e-4)
    assert ((tx + 1) / 2 * b.width, (ty + 1) / 2 * b.height) == pytest.approx(t, abs=1e-5)
    np.testing.assert_array_equal(obs[:6], NavArenaEnv(sequence=[NEAR_TARGET]).reset(seed=0)[0])


def test_info_counts_contact_events_and_actions_in_contact():
    env = NavArenaEnv()
    env.reset(seed=0)
    events = in_contact = 0
    for _ in range(40):  # straight ahead: into the wall, then pressed against it
        *_, info = env.step(np.zeros(1, np.float32))
        events += info["new_contact"]
        in_contact += info["collided"]
        assert (info["collisions"], info["contact_actions"]) == (events, in_contact)
    assert in_contact > events >= 1
    assert info["pose"] == pytest.approx((env._reading.pose.x, env._reading.pose.y,
                                          env._reading.pose.theta_deg))


def test_learning_sequence_is_endless_and_seeded():
    env = NavArenaEnv(sequence="learning", max_actions=3)
    _, info = env.reset(seed=2)
    first = (info["active_target"], env._reading.target_xy)
    env.reset(seed=2)
    assert (env._reading.active_target, env._reading.target_xy) == first
    env.reset(seed=9)
    assert env._reading.target_xy != first[1]  # random free points, drawn from the seed


def test_render_draws_the_arena_and_the_robot():
    env = NavArenaEnv(render_mode="rgb_array", sequence=[NEAR_TARGET])
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    robot_blue = np.all(np.abs(frame.astype(int) - (30, 136, 229)) < 40, axis=2)
    assert 20 < robot_blue.sum() < 0.05 * robot_blue.size
    env.step(np.zeros(1, np.float32))
    assert not np.array_equal(env.render(), frame)  # the robot moved
    assert NavArenaEnv().render() is None  # no render mode: nothing drawn


def test_start_heading_and_arena_options(tmp_path):
    env = NavArenaEnv(heading_deg=-45.0, arena="second_arena")
    _, info = env.reset(seed=0)
    assert info["pose"][2] == pytest.approx(-45.0)
    assert env.arena.name == "second arena" and env.sequence_name == "arena"
    cfg = tmp_path / "c.yaml"
    cfg.write_text("test:\n  max_actions: 7\n")
    assert NavArenaEnv(config=cfg).max_actions == 7


@pytest.mark.parametrize("kwargs, message", [
    ({"reward": "return"}, "reward='return': choose one of task, drf, rf"),
    ({"action": "torque"}, "action='torque': choose one of rotation, weights"),
    ({"sequence": [99]}, "sequence=[99]: targets [99] are not in the arena"),
    ({"sequence": "P9"}, "sequence='P9': 'P9' is not a sequence name"),
    ({"sequence": [1.5]}, "need a name or target numbers"),
    ({"arena": "no_such_arena"}, "arena='no_such_arena': "),
    ({"config": 42}, "config: need an ExperimentConfig or a file path, not int"),
    ({"config": "missing.yaml"}, "config='missing.yaml': "),
    ({"max_actions": 0}, "max_actions=0: need a whole number >= 1"),
    ({"heading_deg": float("nan")}, "heading_deg=nan: need a finite number"),
    ({"render_mode": "human"}, "render_mode='human': choose None or 'rgb_array'"),
])
def test_bad_arguments_give_one_clear_line(kwargs, message):
    with pytest.raises(EnvArgumentError) as exc:
        NavArenaEnv(**kwargs)
    assert message in str(exc.value)
    assert "\n" not in str(exc.value) and isinstance(exc.value, ValueError)


def test_step_before_reset_is_refused():
    with pytest.raises(gymnasium.error.ResetNeeded):
        NavArenaEnv().step(np.zeros(1, np.float32))


def test_the_readme_example_runs(repo, capsys, monkeypatch):
    """In this process (a fresh interpreter's import of cnnav.rl registering the env is the
    entry point test's subject, above; the rest is the same code)."""
    text = (repo / "README.md").read_text()
    block = text.split("<!-- env example")[1].split("```python\n")[1].split("```")[0]
    assert len(block.strip().splitlines()) == 5
    monkeypatch.chdir(repo)
    exec(compile(block, "README.md", "exec"), {"__name__": "__main__"})
    assert capsys.readouterr().out.startswith("(6,) 0 () (")


def test_vectorised_like_any_gymnasium_env():
    v = gymnasium.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync", sequence=[4])
    obs, info = v.reset(seed=[0, 1])
    assert obs.shape == (2, 6) and list(info["active_target"]) == [4, 4]
    obs, r, term, trunc, info = v.step(np.zeros((2, 1), np.float32))
    assert r.shape == (2,) and not term.any() and not trunc.any()
    single = NavArenaEnv(sequence=[4])
    single.reset(seed=1)
    np.testing.assert_array_equal(obs[1], single.step(np.zeros(1, np.float32))[0])
