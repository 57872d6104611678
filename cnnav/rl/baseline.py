"""The deep-RL baselines: SAC and PPO (Stable-Baselines3) trained on
:class:`~cnnav.rl.env.NavArenaEnv` with the motor map's budget, and tested on the compare's
episodes (docs/baselines.md).

The baselines (:data:`VARIANTS`, named in :data:`cnnav.evaluation.SB3_BASELINES`): ``sac`` and
``ppo`` with the config's reward (``baseline.reward``, default the task reward) and the
rotation as their action; ``sac-drf`` and ``ppo-drf`` with DRF, the motor map's signal;
``sac-weights`` and ``ppo-weights`` with the three reflex weights as their action (the
paper's action space); ``sac-pose`` with the true pose and target position in its
observation, an upper bound (the motor map has no such input).

Training (:func:`train_baseline`): the learning arena (``config.arena``), the learning phase's
endless targets (``learning.targets``), episodes truncated at ``baseline.episode_actions``
(default ``test.max_actions``), SB3's algorithm with the ``baseline.sac`` / ``baseline.ppo``
hyperparameters (SB3's defaults otherwise; :func:`hyperparameters` reads every one back from
the model into the run), seeded with the run's seed (Python, numpy, torch and the
environment: SB3's ``seed``), one torch thread. The environment is stepped exactly ``steps``
times (default ``learning.max_actions``, the motor map's budget): a PPO rollout cut short by
the budget is not learned from. The wall time is split into gradient steps (SB3's
``train``, between one rollout's end and the next one's start), environment steps and the
rest (the policy's actions, the buffers, the callbacks).

Testing (:func:`baseline_episode`): an :class:`~cnnav.jobs.test.EpisodeSpec` of the compare
played in the environment, seeded with the spec's seed, the same cap; its policy is the
baseline's name (the deterministic action) or ``NAME-stoch`` (actions sampled from the
policy, torch's generator seeded with the spec's seed). The result is an
:class:`~cnnav.jobs.test.EpisodeResult` like the other policies'.
"""

from __future__ import annotations

import functools
import io
import time
from dataclasses import dataclass, field

import numpy as np

from cnnav.config import ExperimentConfig
from cnnav.errors import CnnavError
from cnnav.evaluation import MOTOR_MAP_BASELINES, SB3_BASELINES, STOCHASTIC
from cnnav.rl import RL_EXTRA_HINT, rl_available

#: the deep-RL algorithms
ALGORITHMS = ("sac", "ppo")


@dataclass(frozen=True)
class Variant:
    """A deep-RL baseline: its algorithm, reward (None: ``baseline.reward``), action
    (``rotation`` or ``weights``) and whether it observes the true pose (an upper bound)."""

    name: str
    algo: str
    reward: str | None = None
    action: str = "rotation"
    pose: bool = False

    def reward_of(self, config: ExperimentConfig) -> str:
        return self.reward or config.baseline.reward


#: name -> baseline
VARIANTS: dict[str, Variant] = {v.name: v for v in (
    Variant("sac", "sac"), Variant("sac-drf", "sac", reward="drf"),
    Variant("sac-weights", "sac", action="weights"), Variant("sac-pose", "sac", pose=True),
    Variant("ppo", "ppo"), Variant("ppo-drf", "ppo", reward="drf"),
    Variant("ppo-weights", "ppo", action="weights"))}
assert tuple(VARIANTS) == SB3_BASELINES

#: the baselines ``cnnav compare --baselines`` knows: the motor map on the task reward, and
#: the deep-RL ones (``cnnav baseline train`` trains these)
BASELINES = MOTOR_MAP_BASELINES + SB3_BASELINES


def require_rl() -> None:
    """Raise a one-line CnnavError naming the extra if gymnasium, SB3 or torch is missing."""
    if not rl_available():
        raise CnnavError(f"the deep-RL baselines need the rl extra: {RL_EXTRA_HINT}")


def check_baselines(names, known=BASELINES, flag: str = "--baselines") -> tuple[str, ...]:
    """The baseline names, checked (known; the rl extra installed for a deep-RL one)."""
    names = tuple(dict.fromkeys(names))
    unknown = [n for n in names if n not in known]
    if unknown:
        raise CnnavError(f"{flag}: {', '.join(unknown)}: choose {', '.join(known)}")
    if any(n in VARIANTS for n in names):
        require_rl()
    return names


def column(name: str, stochastic: bool) -> str:
    """The compare column (an episode's policy) of baseline ``name`` played
    deterministically or stochastically."""
    return name + STOCHASTIC if stochastic else name


def parse_column(policy: str) -> tuple[str, bool]:
    """(baseline name, stochastic) of a compare column."""
    if policy.endswith(STOCHASTIC) and policy.removesuffix(STOCHASTIC) in VARIANTS:
        return policy.removesuffix(STOCHASTIC), True
    return policy, False


def evaluation_columns(config: ExperimentConfig, name: str) -> tuple[str, ...]:
    """The columns a deep-RL baseline gets (``baseline.evaluation``)."""
    mode = config.baseline.evaluation
    return tuple(column(name, s) for s in (False, True)
                 if mode == "both" or (mode == "stochastic") == s)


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
class BaselineOutcome:
    """What a training run made: the SB3 model (zip bytes), its curves, the actions taken,
    the wall time [s] of training and where it went, the seed, the budget, the
    hyperparameters as the model holds them, and the models after the ``snapshots`` actions
    (for the learning curve; the last one is ``model_zip``)."""

    name: str
    model_zip: bytes
    curves: Curves
    actions: int
    wall_s: float
    seed: int
    steps: int
    hyperparameters: dict
    time_split: dict[str, float]
    snapshots: dict[int, bytes] = field(default_factory=dict)

    def summary(self, config: ExperimentConfig) -> dict:
        v = VARIANTS[self.name]
        ends = self.curves.episodes
        return {
            "baseline": self.name, "algorithm": v.algo, "seed": self.seed,
            "budget_actions": self.steps, "actions": self.actions,
            "training_wall_s": self.wall_s, "time_split_s": self.time_split,
            "episodes": len(ends),
            "targets_found": sum(w["targets"] for w in self.curves.windows),
            "collisions": sum(w["collisions"] for w in self.curves.windows),
            "last_episode_return": ends[-1]["return"] if ends else None,
            "reward": v.reward_of(config), "action": v.action,
            "observation": "stimuli + pose and target (upper bound)" if v.pose else "stimuli",
            "episode_actions": config.baseline.episode_actions or config.test.max_actions,
            "hyperparameters": self.hyperparameters,
            "snapshots": sorted(self.snapshots),
        }


def training_env(config: ExperimentConfig, variant: Variant):
    """The environment a baseline trains in: the learning arena and targets, the variant's
    reward, action and observation, the baseline's episode cap."""
    from cnnav.rl.env import LEARNING_SEQUENCE, NavArenaEnv

    b = config.baseline
    return NavArenaEnv(config, sequence=LEARNING_SEQUENCE, reward=variant.reward_of(config),
                       action=variant.action, pose=variant.pose,
                       max_actions=b.episode_actions or config.test.max_actions)


def _plain(value):
    """A hyperparameter as JSON: numbers, strings, lists; anything else as its text."""
    if isinstance(value, bool | int | str) or value is None:
        return value
    if isinstance(value, float):
        return value
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if hasattr(value, "item"):
        return value.item()
    return str(value)


#: the hyperparameters read back from a model, per algorithm
_HYPER = {
    "sac": ("learning_rate", "buffer_size", "learning_starts", "batch_size", "tau", "gamma",
            "gradient_steps", "ent_coef", "target_update_interval", "target_entropy",
            "use_sde", "n_envs"),
    "ppo": ("n_steps", "batch_size", "n_epochs", "learning_rate", "gamma", "gae_lambda",
            "ent_coef", "vf_coef", "max_grad_norm", "normalize_advantage", "use_sde",
            "target_kl", "n_envs"),
}


def hyperparameters(model, algo: str) -> dict:
    """Every hyperparameter of a built SB3 model as it holds them (SB3's defaults where cnnav
    sets none), with the networks' layers and activation."""
    out = {k: _plain(getattr(model, k, None)) for k in _HYPER[algo]}
    if algo == "sac":
        tf = model.train_freq
        out["train_freq"] = [int(tf.frequency), str(getattr(tf.unit, "value", tf.unit))]
    else:
        out["clip_range"] = float(model.clip_range(1.0))
    p = model.policy
    out["net_arch"] = _plain(getattr(p, "net_arch", None))
    out["activation_fn"] = getattr(p, "activation_fn", type(None)).__name__
    out["optimizer"] = type(p.optimizer).__name__ if hasattr(p, "optimizer") else "Adam"
    return out


def make_model(config: ExperimentConfig, variant: Variant, env, total: int):
    """The SB3 model of ``variant`` on ``env``, seeded with ``config.seed``, for a budget of
    ``total`` actions (a PPO rollout is no longer than the budget)."""
    from stable_baselines3 import PPO, SAC

    if variant.algo == "sac":
        s = config.baseline.sac
        return SAC("MlpPolicy", env, learning_rate=s.learning_rate, buffer_size=s.buffer_size,
                   learning_starts=s.learning_starts, batch_size=s.batch_size, tau=s.tau,
                   gamma=s.gamma, train_freq=s.train_freq, gradient_steps=s.gradient_steps,
                   seed=config.seed, device="cpu", verbose=0)
    p = config.baseline.ppo
    return PPO("MlpPolicy", env, n_steps=min(p.n_steps, max(2, total)),
               batch_size=p.batch_size, n_epochs=p.n_epochs, learning_rate=p.learning_rate,
               gamma=p.gamma, seed=config.seed, device="cpu", verbose=0)


def train_baseline(config: ExperimentConfig, name: str, steps: int | None = None,
                   window: int = 500, progress=None, snapshots=()) -> BaselineOutcome:
    """Train the baseline ``name`` for ``budget(config, steps)`` actions, seeded with
    ``config.seed``; keep the model after each of the ``snapshots`` actions (below the
    budget). ``progress(done, total)`` is called every ``window`` actions."""
    require_rl()
    import gymnasium
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    variant = VARIANTS[name]
    total = budget(config, steps)
    torch.set_num_threads(1)
    curves = Curves(window)
    kept: dict[int, bytes] = {}
    wanted = {int(s) for s in snapshots if 0 < s < total}
    clock = {"env": 0.0, "gradient": 0.0}

    class Timed(gymnasium.Wrapper):
        """The environment, its steps timed."""

        def step(self, action):
            t = time.perf_counter()
            out = self.env.step(action)
            clock["env"] += time.perf_counter() - t
            return out

    class Record(BaseCallback):
        """Collect the curves and the snapshots; stop the run once the budget is spent."""

        def _on_training_start(self) -> None:
            self.acc = {"ret": 0.0, "len": 0, "targets": 0, "collisions": 0}
            self.win = {"targets": 0, "collisions": 0, "reward": 0.0, "actions": 0}
            self.ended: float | None = None

        def _on_rollout_end(self) -> None:  # SB3 trains between a rollout's end and the next
            self.ended = time.perf_counter()

        def _on_rollout_start(self) -> None:
            if self.ended is not None:
                clock["gradient"] += time.perf_counter() - self.ended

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
            if n in wanted:
                buf = io.BytesIO()
                self.model.save(buf)
                kept[n] = buf.getvalue()
            return n < total

    env = Timed(training_env(config, variant))
    model = make_model(config, variant, env, total)
    t0 = time.perf_counter()
    model.learn(total_timesteps=total, callback=Record(), progress_bar=False)
    wall = time.perf_counter() - t0
    buf = io.BytesIO()
    model.save(buf)
    env.close()
    split = {"gradient_steps": clock["gradient"], "env_steps": clock["env"],
             "rest": wall - clock["gradient"] - clock["env"]}
    return BaselineOutcome(name, buf.getvalue(), curves, int(model.num_timesteps), wall,
                           config.seed, total, hyperparameters(model, variant.algo), split,
                           kept)


@functools.lru_cache(maxsize=8)
def load_sb3(algo: str, model_zip: bytes):
    """The SB3 model of a zip's bytes, once per process and model (a compare worker plays a
    seed's episodes with one model; building it with its optimiser costs ~0.1 s; the model
    only predicts, so the episodes can share it)."""
    require_rl()
    import torch
    from stable_baselines3 import PPO, SAC

    torch.set_num_threads(1)
    return {"sac": SAC, "ppo": PPO}[algo].load(io.BytesIO(model_zip), device="cpu")


@dataclass
class BaselinePolicy:
    """A trained baseline as a policy of the compare: the action for an observation,
    deterministic or sampled (from torch's generator: :func:`baseline_episode` seeds it)."""

    algo: str
    model_zip: bytes
    stochastic: bool = False

    def __post_init__(self):
        self._model = load_sb3(self.algo, self.model_zip)

    def act(self, obs: np.ndarray) -> np.ndarray:
        action, _ = self._model.predict(obs, deterministic=not self.stochastic)
        return action


def baseline_episode(config: ExperimentConfig, spec, model_zip: bytes, keep_traj: bool = False):
    """Play the episode ``spec`` (an :class:`~cnnav.jobs.test.EpisodeSpec` whose policy is a
    baseline's column) with the model; returns its :class:`~cnnav.jobs.test.EpisodeResult`
    and, if ``keep_traj``, a :class:`~cnnav.recording.trajectory.TrajectoryRecorder` of it
    (for the figures)."""
    import torch

    from cnnav.jobs.test import EpisodeResult
    from cnnav.recording.trajectory import TrajectoryRecorder
    from cnnav.rl.env import NavArenaEnv

    name, stochastic = parse_column(spec.policy)
    v = VARIANTS[name]
    policy = BaselinePolicy(v.algo, model_zip, stochastic)
    env = NavArenaEnv(config, arena=spec.arena, sequence=list(spec.sequence),
                      heading_deg=spec.heading_deg, reward=v.reward_of(config),
                      action=v.action, pose=v.pose, max_actions=spec.max_actions)
    t0 = time.perf_counter()
    if stochastic:
        torch.manual_seed(spec.seed)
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
