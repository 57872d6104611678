"""The control architecture (SPEC §1, paper Fig. 1): perceive -> select -> act -> learn.

One :class:`Controller` per phase holds the learned state (sensing-neuron steps theta and
their noise width m, the pattern vector, the previous rotation and reward); the math lives in
pure functions of :mod:`cnnav.model.stimuli`, :mod:`cnnav.model.sensing`, :mod:`cnnav.model.rdcnn`,
:mod:`cnnav.model.selection`, :mod:`cnnav.model.behaviours` and :mod:`cnnav.model.reward`.

Policies (SPEC §5, paper §4.3):
  ``learned`` -- the pattern vector and sensing neurons of a model (or of the learning run);
  ``fixed``   -- K_o, K_a, K_p of the config for every pattern (the architecture without the
                 RD-CNN's modulation);
  ``random``  -- fresh simplex-random k per pattern, identity sensing neurons, no learning
                 (the architecture at the start of learning).
A pattern that a learned model has never seen gets a fresh entry with random k, as at its
first occurrence during learning.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from cnnav.config import ExperimentConfig
from cnnav.model.behaviours import behaviour_rotations, final_action
from cnnav.model.rdcnn import Settler, initial_conditions
from cnnav.model.reward import COMPONENT_SN, Reward, reward, worst_component
from cnnav.model.selection import (
    PatternState,
    PatternVector,
    decay_sigma,
    efferent_update,
    exploration_noise,
    update_baseline,
)
from cnnav.model.sensing import afferent_update, initial_theta, sn_outputs
from cnnav.model.stimuli import scale_distance, stimuli
from cnnav.modelfile import ModelFile, SensingState

PolicyName = Literal["learned", "fixed", "random"]
POLICIES: tuple[str, ...] = ("learned", "fixed", "random")

_ZERO3 = np.zeros(3)


@dataclass(frozen=True, slots=True)
class Decision:
    """What the controller decided for one reading (before the action)."""

    stimuli: tuple[float, ...]
    sn: tuple[float, ...]
    code: int
    new_pattern: bool
    settled: bool
    settle_time: float
    k: np.ndarray
    noise: np.ndarray
    sigma: float
    rotations: tuple[float, float, float]
    a_f: float


@dataclass(frozen=True, slots=True)
class Outcome:
    """What the controller made of the reading after the action."""

    reward: Reward
    drf: float
    efferent: bool
    afferent: str | None


class Controller:
    """Representation layer, basic behaviours and motivation of one robot.

    Inputs : a :class:`~cnnav.robot.interface.Reading` per step.
    Outputs: :meth:`decide` -> :class:`Decision` (the rotation A_F [deg] to execute, then the
             config's forward move); :meth:`observe` -> :class:`Outcome` (reward, learning).
    State  : ``theta`` (6, bins) SN steps, ``m`` afferent noise width, ``patterns``,
             ``prev_rotation`` A_F(t-1) [deg], ``prev_reward`` RF(t-1), ``step``.
    ``learning=True`` adds exploration noise and applies the efferent and afferent updates.
    All randomness comes from ``rng``, the run's one generator.
    """

    def __init__(self, config: ExperimentConfig, rng: np.random.Generator,
                 policy: PolicyName = "learned", learning: bool = False,
                 model: ModelFile | None = None, settler: Settler | None = None):
        if policy not in POLICIES:
            raise ValueError(f"unknown policy {policy!r}; expected one of {POLICIES}")
        if learning and policy != "learned":
            raise ValueError("only the learned policy learns")
        self.config = config
        self.rng = rng
        self.policy = policy
        self.learning = learning
        self.settle = settler or Settler(config.rdcnn)
        fixed = config.behaviours.fixed
        self._fixed_k = np.array([fixed.k_o, fixed.k_a, fixed.k_p])
        if model is not None and policy == "learned":
            self.theta = np.array(model.sensing.theta, dtype=np.float64)
            self.m = model.sensing.m
            self.patterns = PatternVector.from_entries(model.patterns)
            if self.theta.shape != (6, config.sensing.bins):
                raise ValueError(f"model has {self.theta.shape[1]} SN bins, config "
                                 f"{config.sensing.bins}")
        else:
            self.theta = initial_theta(config.sensing)
            self.m = config.sensing.m0
            self.patterns = PatternVector()
        self.prev_rotation = 0.0
        self.prev_reward: Reward | None = None
        self.step = 0
        self._entry: PatternState | None = None

    # -- the loop's stages ------------------------------------------------------------------
    def start(self, reading) -> None:
        """Begin an episode at ``reading``: no previous rotation, RF(0) from the reading."""
        self.prev_rotation = 0.0
        self.prev_reward = self._reward(0.0, reading)

    def decide(self, reading) -> Decision:
        """Perceive (stimuli -> SN -> RD-CNN pattern), select weights, combine behaviours."""
        cfg = self.config
        st = stimuli(reading, self.prev_rotation, cfg)
        sn = sn_outputs(np.asarray(st), self.theta)
        x1, x2 = initial_conditions(sn, self.rng, cfg.rdcnn.x2_init)
        res = self.settle(x1, x2)
        code = int(res.codes)
        entry, new = self.patterns.get_or_create(code, self.step, cfg.learning.sigma0, self.rng)
        self._entry = entry
        k = self._fixed_k if self.policy == "fixed" else entry.k
        g = exploration_noise(entry.sigma, self.rng) if self.learning else _ZERO3
        rotations = behaviour_rotations(reading, self.prev_rotation, cfg.behaviours,
                                        cfg.robot.sonar)
        a_f = final_action(k + g, rotations, cfg.behaviours.max_turn_deg)
        return Decision(st, tuple(float(v) for v in sn), code, new, bool(res.settled),
                        float(res.time), k.copy(), g, entry.sigma, rotations, a_f)

    def observe(self, decision: Decision, after) -> Outcome:
        """Reward the action; while learning, update the motor map and the sensing neurons."""
        rw = self._reward(decision.a_f, after)
        drf = rw.rf - self.prev_reward.rf
        entry = self._entry
        moved, afferent = False, None
        if self.learning:
            entry.k, moved = efferent_update(entry.k, decision.noise, drf, entry.b,
                                             self.config.learning)
            entry.sigma = decay_sigma(entry.sigma, self.config.learning)
            entry.b = update_baseline(entry.b, drf, self.config.learning)
            if drf < 0:
                afferent = worst_component(rw, self.prev_reward, self.config.reward)
                sn = COMPONENT_SN[afferent]
                self.theta = afferent_update(self.theta, sn, decision.stimuli[sn], self.m,
                                             self.config.sensing, self.rng)
            self.m *= self.config.sensing.aging
        entry.count += 1
        entry.last_step = self.step
        self.prev_rotation = decision.a_f
        self.prev_reward = rw
        self.step += 1
        return Outcome(rw, drf, moved, afferent)

    # -- helpers ----------------------------------------------------------------------------
    def _reward(self, rotation_deg: float, reading) -> Reward:
        s = self.config.robot.sonar
        d = tuple(scale_distance(v, s.min_m, s.max_m)
                  for v in (reading.d_front, reading.d_left, reading.d_right))
        return reward(rotation_deg, d, reading.target_bearing_deg,
                      self.config.behaviours.max_turn_deg, self.config.reward)

    def model(self) -> ModelFile:
        """The learned state as a model file."""
        return ModelFile(
            config_digest=self.config.model_digest(),
            sensing=SensingState(theta=tuple(tuple(float(v) for v in row) for row in self.theta),
                                 m=float(self.m)),
            patterns=self.patterns.entries(),
        )
