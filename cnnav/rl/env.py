"""The arena as a Gymnasium environment: ``gymnasium.make("cnnav/NavArena-v0")``.

The environment drives the same :class:`~cnnav.robot.sim.SimRobot`, computes the same six
stimuli (:func:`cnnav.model.stimuli.stimuli`) as the controller, on the same target sequences
(the config's P0-P3, an arena's own, or the endless learning sequence of
:func:`cnnav.jobs.learn.learning_targets`), and rewards the task
(:func:`cnnav.model.reward.task_reward`) or, as options, the paper's RF or DRF
(:func:`cnnav.model.reward.reading_reward`). It replaces the controller's perception and motor
map by the agent: the agent's action *is* the final rotation A_F (or, ``action="weights"``,
the three reflex weights of Eq. 4, as the motor map's), except after an action that pressed
the front bumper, when the bumper reflex drives (as it does for every policy:
:func:`cnnav.model.behaviours.bumper_escape`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from cnnav.arena import Arena
from cnnav.config import ExperimentConfig, load_config
from cnnav.errors import CnnavError, ConfigError
from cnnav.model.behaviours import behaviour_rotations, bumper_escape, final_action
from cnnav.model.reward import reading_reward, reading_task_reward
from cnnav.model.stimuli import stimuli
from cnnav.robot.geodesic import GeodesicField
from cnnav.robot.interface import Action, Pose, Reading
from cnnav.robot.placement import load_placed_arena
from cnnav.robot.sim import SimRobot

#: the reward options: the task reward, RF(t) itself, or its increase DRF = RF(t) - RF(t-1)
REWARDS = ("task", "drf", "rf")
#: the action options: the rotation A_F, or the reflex weights (k_o, k_a, k_p) of Eq. 4
ACTIONS = ("rotation", "weights")
#: the ``sequence`` that means the learning phase's endless targets (config ``learning.targets``)
LEARNING_SEQUENCE = "learning"


class EnvArgumentError(ConfigError, ValueError):
    """A bad constructor argument of :class:`NavArenaEnv` (one clear line; a ValueError too)."""


class NavArenaEnv(gymnasium.Env):
    """A simulated Pioneer P3-AT seeking a sequence of targets in an arena (paper §4).

    Description:
        The robot starts at the arena's start pose (or ``heading_deg``) with the first target
        of ``sequence`` active. Each step is one whole action of the paper's robot: rotate on
        the spot by the agent's A_F, then drive the config's ``behaviours.forward_m`` (less if
        a wall blocks it). A target is found when the robot's centre enters its radius; the
        next one of the sequence becomes active.

    Observation (``Box`` float32):
        the six scaled stimuli the controller sees, in [-1, 1], order F, L, R, T, O, P (front,
        left, right obstacle distance, target distance, previous rotation, target phase;
        :mod:`cnnav.model.stimuli`). With ``raw_sensors=True`` followed by the raw sensor
        values: every sonar of the ring [m, ``robot.sonar.min_m``..``max_m``], the sensed
        target phase [deg, + = left; 0 if unheard] and distance [m; ``robot.target.range_m``
        if unheard]. With ``pose=True`` (an upper bound, not a fair comparison: the motor map
        has no such input) then the true pose and the active target's true position: x, y
        (scaled to [-1, 1] over the arena's bounds), cos and sin of the heading, the target's
        x, y (scaled; 0, 0 when none is active).

    Action (``Box`` float32):
        ``action="rotation"`` (default), shape (1,): the rotation in [-1, 1] times
        ``behaviours.max_turn_deg`` [deg, + = left], clipped to [-1, 1]; then the forward
        move. ``action="weights"``, shape (3,): the reflex weights of Eq. 4, each of [-1, 1]
        mapped to k in [0, 1] (the motor map's range, SPEC §5: ``k = (a + 1) / 2``), order
        k_o, k_a, k_p; the rotation is A_F = k_o A_o + k_a A_a + k_p A_p clipped to
        ``max_turn_deg``, with the controller's reflexes A_o, A_a, A_p
        (:func:`cnnav.model.behaviours.behaviour_rotations`): the paper's action space, what
        the motor map chooses per pattern.

    Reward (and the ground truth it uses):
        ``"task"`` (default), :func:`cnnav.model.reward.task_reward` with ``reward.task``:
        ``target_bonus`` (10) per target found, plus ``progress_per_m`` (1 per m) times the
        decrease of the *geodesic* distance to the target active when the action began,
        minus ``contact_penalty`` (1) per contact event, minus ``step_cost`` (0.01). Ground
        truth: the true pose before and after the action, the active target's true position,
        and the arena's free space (:class:`cnnav.robot.geodesic.GeodesicField`: a 5 cm grid
        of the points the robot's centre can pass, the distance field computed once per
        target). ``"drf"``: DRF = RF(t) - RF(t-1), the increase of the paper's reward (Eq. 3,
        :mod:`cnnav.model.reward`), RF(0) of the reset reading with no previous rotation, as
        the controller; ``"rf"``: RF(t) itself. RF's ground truth is the true bearing of the
        active target (RF_p), as the controller's; its other terms are the sensed sonar
        pairs and the executed rotation. RF has no target term and is never positive
        (every action costs; turning on the spot costs least); DRF's return telescopes to
        RF(T) - RF(0), and a find usually lowers it (the next target's bearing is worse):
        neither rewards the task, which is why ``"task"`` is the default (docs/baselines.md).

    Episode:
        terminated when the target sequence is done (never for ``sequence="learning"``),
        truncated after ``max_actions`` actions (default ``test.max_actions``, the test
        phase's cap).

    Seeding:
        ``reset(seed=S)`` seeds ``self.np_random``, the one generator of the episode: sonar
        noise, the moving target and the learning targets draw from it; the same seed and
        actions give the same observations, rewards and infos.

    Info (after reset and every step):
        ``collisions`` contact events so far (actions in which a contact began, the paper's
        count, docs/collisions.md), ``contact_actions`` actions in contact so far,
        ``collided`` / ``new_contact`` of this action, ``targets_found`` (numbers, in order),
        ``found_now`` (those found during this action),
        ``active_target`` (None when done), ``pose`` (x [m], y [m], heading [deg]),
        ``actions``, ``rotation_deg`` (the rotation of the last action [deg]: the agent's, or
        the bumper reflex's), ``reflex`` (the bumper reflex drove it), ``rf``, ``drf``,
        ``progress_m`` (the geodesic progress of the action [m]) and ``task`` (its task
        reward), whatever the reward option.

    Parameters:
        config: an :class:`ExperimentConfig`, or the path of a config file (default:
        ``ExperimentConfig()``, equal to configs/default.yaml); arena: a bundled arena's name
        or an arena file (default ``config.arena``); sequence: a config sequence name (P0-P3),
        ``"arena"`` (the arena's own), ``"learning"``, or target numbers (a list, or text
        like ``"1,3"``); default P0 in the config's arena, else the arena's own; heading_deg:
        the start heading [deg] (default the arena's start pose); reward: ``"task"``,
        ``"drf"`` or ``"rf"``; action: ``"rotation"`` or ``"weights"``; raw_sensors: append
        the raw sensor values; pose: append the true pose and target position (an upper
        bound); max_actions: the truncation cap; render_mode: None or ``"rgb_array"`` (arena,
        path and robot, as an RGB array).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, config: ExperimentConfig | str | Path | None = None,
                 arena: str | Path | None = None, sequence: str | Sequence[int] | None = None,
                 heading_deg: float | None = None, reward: str = "task",
                 raw_sensors: bool = False, max_actions: int | None = None,
                 render_mode: str | None = None, action: str = "rotation", pose: bool = False):
        self.config = _config(config)
        cfg = self.config
        if reward not in REWARDS:
            raise EnvArgumentError(f"reward={reward!r}: choose one of {', '.join(REWARDS)}")
        if action not in ACTIONS:
            raise EnvArgumentError(f"action={action!r}: choose one of {', '.join(ACTIONS)}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise EnvArgumentError(f"render_mode={render_mode!r}: choose None or 'rgb_array'")
        if max_actions is None:
            max_actions = cfg.test.max_actions
        if isinstance(max_actions, bool) or not isinstance(max_actions, int) or max_actions < 1:
            raise EnvArgumentError(f"max_actions={max_actions!r}: need a whole number >= 1")
        if heading_deg is not None and not (isinstance(heading_deg, int | float)
                                            and math.isfinite(heading_deg)):
            raise EnvArgumentError(f"heading_deg={heading_deg!r}: need a finite number [deg]")
        arena_path = cfg.arena if arena is None else str(arena)
        try:
            self.arena: Arena = load_placed_arena(arena_path, cfg.robot.body)
        except CnnavError as exc:
            raise EnvArgumentError(f"arena={arena_path!r}: {exc.problems[0]}") from None
        self.sequence_name, self.sequence = _sequence(cfg, self.arena, sequence,
                                                      default_arena=arena is None)
        self.heading_deg = None if heading_deg is None else float(heading_deg)
        self.reward_kind = reward
        self.action_kind = action
        self.raw_sensors = raw_sensors
        self.pose = bool(pose)
        self.max_actions = max_actions
        self.render_mode = render_mode
        self.robot = SimRobot(cfg, self.arena)
        self.geodesic = GeodesicField(self.arena)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3 if action == "weights" else 1,),
                                       dtype=np.float32)
        self.observation_space = _observation_space(cfg, raw_sensors, self.pose)
        self._reading: Reading | None = None
        self._prev_rotation = 0.0
        self._prev_rf = 0.0
        self._counts = {"actions": 0, "collisions": 0, "contact_actions": 0}
        self._found: list[int] = []
        self._path: list[tuple[float, float]] = []
        self._reflex = False

    # ------------------------------------------------------------------ Gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        cfg = self.config
        pose = self.arena.start_pose()
        if self.heading_deg is not None:
            pose = Pose(pose.x, pose.y, self.heading_deg)
        targets = self._targets()
        reading = self.robot.reset(rng=self.np_random, pose=pose, targets=targets)
        self._reading = reading
        self._prev_rotation = 0.0
        self._prev_rf = reading_reward(0.0, reading, cfg).rf
        self._counts = {"actions": 0, "collisions": 0, "contact_actions": 0}
        self._found = []
        self._path = [(reading.pose.x, reading.pose.y)]
        self._reflex = False
        return self._observation(reading), self._info(reading, self._prev_rf, 0.0, 0.0, 0.0)

    def step(self, action):
        if self._reading is None:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        cfg = self.config
        r0 = self._reading
        rotation, back, forward = self._rotation(action, r0), 0.0, cfg.behaviours.forward_m
        escape = bumper_escape(r0.bumpers, r0.d_left, r0.d_right, cfg.behaviours.bumper,
                               cfg.robot.bumpers.segments,
                               self._prev_rotation if self._reflex else None, r0.turned_deg,
                               0.0 if self._reflex else r0.moved_m / cfg.behaviours.forward_m)
        if escape is not None:  # the bumper reflex drives this action, as for the controller
            (rotation, back), forward = escape, 0.0
        self.robot.act(Action(rotation, forward, back))  # (back off), rotate, move forward
        reading = self.robot.sense()                                 # the world after the action
        rf = reading_reward(rotation, reading, cfg).rf               # RF(t), Eq. 3
        drf = rf - self._prev_rf
        progress = self.geodesic.progress_m(r0, reading)
        task = reading_task_reward(r0, reading, self.geodesic, cfg.reward.task)
        self._prev_rotation, self._prev_rf, self._reading = rotation, rf, reading
        self._reflex = escape is not None
        c = self._counts
        c["actions"] += 1
        c["collisions"] += int(reading.new_contact)
        c["contact_actions"] += int(reading.collided)
        self._found.extend(reading.targets_found)
        self._path.append((reading.pose.x, reading.pose.y))
        terminated = bool(reading.done)
        truncated = not terminated and c["actions"] >= self.max_actions
        r = {"task": task, "drf": drf, "rf": rf}[self.reward_kind]
        return (self._observation(reading), float(r), terminated, truncated,
                self._info(reading, rf, drf, progress, task, reading.targets_found))

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from cnnav.draw.env import render_rgb

        return render_rgb(self.arena, self.config, self._reading, self._path)

    def close(self):
        self.robot.close()

    # ------------------------------------------------------------------ helpers
    def _targets(self):
        if self.sequence_name == LEARNING_SEQUENCE:
            from cnnav.jobs.learn import learning_targets

            return learning_targets(self.config, self.arena, self.np_random)
        return list(self.sequence)

    def _rotation(self, action, reading: Reading) -> float:
        """The rotation [deg] the agent's ``action`` asks for at ``reading``."""
        cfg = self.config
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(-1), -1.0, 1.0)
        if self.action_kind == "rotation":
            return float(a[0]) * cfg.behaviours.max_turn_deg
        k = ((a[:3] + 1.0) / 2.0).tolist()
        rotations = behaviour_rotations(reading, self._prev_rotation, cfg.behaviours,
                                        cfg.robot.sonar)
        return final_action(k, rotations, cfg.behaviours.max_turn_deg)

    def _observation(self, reading: Reading) -> np.ndarray:
        obs = list(stimuli(reading, self._prev_rotation, self.config))
        if self.raw_sensors:
            t = self.config.robot.target
            heard = reading.target_detected
            obs += list(reading.sonar)
            obs += [reading.target_phase_deg if heard else 0.0,
                    reading.target_distance_m if heard else t.range_m]
        if self.pose:
            b, p = self.arena.bounds, reading.pose
            sx, sy = 2.0 / b.width, 2.0 / b.height
            th = math.radians(p.theta_deg)
            tx, ty = ((reading.target_xy[0] - b.xmin) * sx - 1.0,
                      (reading.target_xy[1] - b.ymin) * sy - 1.0) if reading.target_xy else (0, 0)
            obs += [(p.x - b.xmin) * sx - 1.0, (p.y - b.ymin) * sy - 1.0, math.cos(th),
                    math.sin(th), tx, ty]
        low, high = self.observation_space.low, self.observation_space.high
        return np.clip(np.asarray(obs, dtype=np.float32), low, high)

    def _info(self, reading: Reading, rf: float, drf: float, progress: float, task: float,
              found_now: tuple[int, ...] = ()) -> dict[str, Any]:
        p = reading.pose
        return {**self._counts, "collided": bool(reading.collided),
                "new_contact": bool(reading.new_contact),
                "targets_found": tuple(int(t) for t in self._found),
                "found_now": tuple(int(t) for t in found_now),
                "active_target": reading.active_target,
                "pose": (float(p.x), float(p.y), float(p.theta_deg)),
                "rotation_deg": float(self._prev_rotation), "reflex": self._reflex,
                "rf": float(rf), "drf": float(drf), "progress_m": float(progress),
                "task": float(task)}


def _config(config) -> ExperimentConfig:
    if config is None:
        return ExperimentConfig()
    if isinstance(config, ExperimentConfig):
        return config
    if isinstance(config, str | Path):
        try:
            return load_config(config)
        except CnnavError as exc:
            raise EnvArgumentError(f"config={str(config)!r}: {exc.problems[0]}") from None
    raise EnvArgumentError(f"config: need an ExperimentConfig or a file path, not "
                           f"{type(config).__name__}")


def _sequence(config: ExperimentConfig, arena: Arena, sequence,
              default_arena: bool) -> tuple[str, tuple[int, ...]]:
    """(name, target numbers) of the ``sequence`` option; ``learning``: (learning, ())."""
    from cnnav.jobs.test import resolve_sequence

    if sequence == LEARNING_SEQUENCE:
        return LEARNING_SEQUENCE, ()
    text = sequence
    if sequence is not None and not isinstance(sequence, str):
        try:
            text = ",".join(str(operator_index(i)) for i in sequence)
        except TypeError:
            raise EnvArgumentError(f"sequence={sequence!r}: need a name or target numbers "
                                   "(ints)") from None
    try:
        return resolve_sequence(config, arena, text, default_arena)
    except CnnavError as exc:
        msg = exc.problems[0].removeprefix("--sequence: ").removeprefix(f"{text}: ")
        raise EnvArgumentError(f"sequence={sequence!r}: {msg}") from None


def operator_index(i) -> int:
    """``i`` as an int if it is an integer (not a bool, not a float)."""
    import operator

    if isinstance(i, bool):
        raise TypeError("bool")
    return operator.index(i)


def _observation_space(config: ExperimentConfig, raw_sensors: bool, pose: bool) -> spaces.Box:
    low, high = [-1.0] * 6, [1.0] * 6
    if raw_sensors:
        s, t = config.robot.sonar, config.robot.target
        n = len(s.ring)
        low += [s.min_m] * n + [-180.0, 0.0]
        high += [s.max_m] * n + [180.0, t.range_m]
    if pose:
        low += [-1.0] * 6
        high += [1.0] * 6
    return spaces.Box(np.array(low, dtype=np.float32), np.array(high, dtype=np.float32),
                      dtype=np.float32)
