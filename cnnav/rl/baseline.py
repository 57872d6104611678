"""The deep-RL baseline: PPO (Stable-Baselines3) trained on :class:`~cnnav.rl.env.NavArenaEnv`
with the motor map's budget, and tested on the compare's episodes.

Training (:func:`train_ppo`): the learning arena (``config.arena``), the learning phase's
endless targets (``learning.targets``), episodes truncated at ``baseline.episode_actions``
(default ``test.max_actions``), reward ``baseline.reward``, SB3's default PPO with the
``baseline`` section's hyperparameters, seeded with the run's seed (Python, numpy, torch and
the environment: SB3's ``seed``), one torch thread. The environment is stepped exactly
``steps`` times (default ``learning.max_actions``, the motor map's budget): a rollout cut
short by the budget is not learned from.

Testing (:func:`ppo_episode`): an :class:`~cnnav.jobs.test.EpisodeSpec` of the compare played
in the environment with the policy's deterministic action, seeded with the spec's seed, the
same cap; the result is an :class:`~cnnav.jobs.test.EpisodeResult` like the other policies'.
"""

from __future__ import annotations

import functools
import io
import time
from dataclasses import dataclass, field

import numpy as np

from cnnav.config import ExperimentConfig
from cnnav.errors import CnnavError
from cnnav.rl import RL_EXTRA_HINT, rl_available

#: the baselines ``cnnav baseline train`` and ``cnnav compare --baselines`` know
BASELINES = ("ppo",)


def require_rl() -> None:
    """Raise a one-line CnnavError naming the extra if gymnasium, SB3 or torch is missing."""
    if not rl_available():
        raise CnnavError(f"the PPO baseline needs the rl extra: {RL_EXTRA_HINT}")


def check_baselines(names) -> tuple[str, ...]:
    """The ``--baselines`` names, checked (known, rl extra installed)."""
    names = tuple(dict.fromkeys(names))
    unknown = [n for n in names if n not in BASELINES]
    if unknown:
        raise CnnavError(f"--baselines: {', '.join(unknown)}: choose {', '.join(BASELINES)}")
    if names:
        require_rl()
    return names


def budget(config: ExperimentConfig, steps: int | None = None, flag: str = "--steps") -> int:
    """The training budget [actions]: ``steps`` (the option ``flag``), else ``baseline.steps``,
    else the motor map's ``learning.max_actions``."""
    if steps is not None:
        if steps < 1:
            raise CnnavError(f"{flag}: must be at least 1 (got {steps})")
        return steps
    return config.baseline.steps or config.learning.max_actions


@dataclass
class Curves:
    """Learning curves of a training run: per finished episode (end action, return, length,
    targets, contact events) and per window of ``window`` actions (targets, contact events,
    reward)."""

    window: int
    episodes: list[dict] = field(default_factory=list)
    windows: list[dict] = field(default_factory=list)

    def to_json(self) -> dict:
        return {"window": self.window, "episodes": self.episodes, "windows": self.windows}


@dataclass
class PPOOutcome:
    """What a training run made: the SB3 model (zip bytes), its curves, the actions taken,
    the wall time [s] of training, the seed."""

    model_zip: bytes
    curves: Curves
    actions: int
    wall_s: float
    seed: int
    steps: int

    def summary(self, config: ExperimentConfig) -> dict:
        b = config.baseline
        ends = self.curves.episodes
        return {
            "baseline": "ppo", "seed": self.seed, "budget_actions": self.steps,
            "actions": self.actions, "training_wall_s": self.wall_s,
            "episodes": len(ends),
            "targets_found": sum(w["targets"] for w in self.curves.windows),
            "collisions": sum(w["collisions"] for w in self.curves.windows),
            "last_episode_return": ends[-1]["return"] if ends else None,
            "reward": b.reward, "episode_actions": b.episode_actions or config.test.max_actions,
            "ppo": {"n_steps": b.n_steps, "batch_size": b.batch_size, "n_epochs": b.n_epochs,
                    "learning_rate": b.learning_rate, "gamma": b.gamma},
        }


def training_env(config: ExperimentConfig):
    """The environment PPO trains in: the learning arena and targets, the baseline's reward
    and episode cap."""
    from cnnav.rl.env import LEARNING_SEQUENCE, NavArenaEnv

    b = config.baseline
    return NavArenaEnv(config, sequence=LEARNING_SEQUENCE, reward=b.reward,
                       max_actions=b.episode_actions or config.test.max_actions)


def train_ppo(config: ExperimentConfig, steps: int | None = None, window: int = 500,
              progress=None) -> PPOOutcome:
    """Train PPO for ``budget(config, steps)`` actions, seeded with ``config.seed``.
    ``progress(done, total)`` is called every ``window`` actions."""
    require_rl()
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    total = budget(config, steps)
    b = config.baseline
    torch.set_num_threads(1)
    curves = Curves(window)

    class Record(BaseCallback):
        """Collect the curves; stop the run once the budget is spent."""

        def _on_training_start(self) -> None:
            self.acc = {"ret": 0.0, "len": 0, "targets": 0, "collisions": 0}
            self.win = {"targets": 0, "collisions": 0, "reward": 0.0, "actions": 0}

        def _on_step(self) -> bool:
            info, r = self.locals["infos"][0], float(self.locals["rewards"][0])
            found, hit = len(info["found_now"]), int(info["new_contact"])
            a, w = self.acc, self.win
            a["ret"] += r
            a["len"] += 1
            a["targets"] += found
            a["collisions"] += hit
            w["targets"] += found
            w["collisions"] += hit
            w["reward"] += r
            w["actions"] += 1
            n = self.num_timesteps
            if self.locals["dones"][0]:
                curves.episodes.append({"end": n, "return": a["ret"], "length": a["len"],
                                        "targets": a["targets"], "collisions": a["collisions"]})
                self.acc = {"ret": 0.0, "len": 0, "targets": 0, "collisions": 0}
            if w["actions"] == window or n >= total:
                curves.windows.append({"end": n, **w})
                self.win = {"targets": 0, "collisions": 0, "reward": 0.0, "actions": 0}
                if progress is not None:
                    progress(n, total)
            return n < total

    env = training_env(config)
    model = PPO("MlpPolicy", env, n_steps=min(b.n_steps, max(2, total)),
                batch_size=b.batch_size, n_epochs=b.n_epochs, learning_rate=b.learning_rate,
                gamma=b.gamma, seed=config.seed, device="cpu", verbose=0)
    t0 = time.perf_counter()
    model.learn(total_timesteps=total, callback=Record(), progress_bar=False)
    wall = time.perf_counter() - t0
    buf = io.BytesIO()
    model.save(buf)
    env.close()
    return PPOOutcome(buf.getvalue(), curves, int(model.num_timesteps), wall, config.seed,
                      total)


@functools.lru_cache(maxsize=4)
def load_ppo(model_zip: bytes):
    """The SB3 PPO model of a zip's bytes, once per process and model (a compare worker plays
    a seed's episodes with one model; building it with its optimiser costs ~0.1 s; the model
    only predicts, deterministically, so the episodes can share it)."""
    require_rl()
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    return PPO.load(io.BytesIO(model_zip), device="cpu")


@dataclass
class PPOPolicy:
    """A trained PPO model as a policy of the compare: the action for an observation (the six
    stimuli), deterministic."""

    model_zip: bytes
    name: str = "ppo"

    def __post_init__(self):
        self._model = load_ppo(self.model_zip)

    def act(self, obs: np.ndarray) -> np.ndarray:
        action, _ = self._model.predict(obs, deterministic=True)
        return action


def ppo_episode(config: ExperimentConfig, spec, model_zip: bytes, keep_traj: bool = False):
    """Play the episode ``spec`` (an :class:`~cnnav.jobs.test.EpisodeSpec` of policy ppo) with
    the model; returns its :class:`~cnnav.jobs.test.EpisodeResult` and, if ``keep_traj``, a
    :class:`~cnnav.recording.trajectory.TrajectoryRecorder` of it (for the figures)."""
    from cnnav.jobs.test import EpisodeResult
    from cnnav.recording.trajectory import TrajectoryRecorder
    from cnnav.rl.env import NavArenaEnv

    policy = PPOPolicy(model_zip)
    env = NavArenaEnv(config, arena=spec.arena, sequence=list(spec.sequence),
                      heading_deg=spec.heading_deg, reward=config.baseline.reward,
                      max_actions=spec.max_actions)
    t0 = time.perf_counter()
    obs, info = env.reset(seed=spec.seed)
    traj = TrajectoryRecorder(env._reading)
    found_at: list[int] = []
    step, done = 0, False
    while True:
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
        traj.record_reading(step, env._reading)
        found_at += [step] * len(info["found_now"])
        step += 1
        if terminated or truncated:
            done = terminated
            break
    env.close()
    result = EpisodeResult(
        spec=spec, arena_name=env.arena.name, actions=info["actions"],
        collisions=info["collisions"], contact_actions=info["contact_actions"], finished=done,
        stop_reason="done" if done else "max_actions", targets_found=info["targets_found"],
        found_at=tuple(found_at), patterns_used=0, unseen_patterns=None,
        path_length_m=traj.path_length_m(),
        wall_s=time.perf_counter() - t0)
    return result, traj if keep_traj else None
