"""The control architecture (SPEC §1, paper Fig. 1): perceive -> select -> act -> learn.

One :class:`Controller` per phase holds the learned state (sensing-neuron steps theta and
their noise width m, the pattern vector, the previous rotation and reward); the math lives in
pure functions of :mod:`cnnav.model.stimuli`, :mod:`cnnav.model.sensing`, :mod:`cnnav.model.rdcnn`,
:mod:`cnnav.model.selection`, :mod:`cnnav.model.behaviours` and :mod:`cnnav.model.reward`; the
weights of a pattern come from a :class:`~cnnav.model.policies.Policy` (learned, fixed,
random). A pattern that a learned model has never seen gets a fresh entry with random k, as at
its first occurrence during learning; the fixed policy's pattern vector records the patterns
too (their k unused).

:class:`Decision` and :class:`Outcome` declare their quantities with units
(:func:`cnnav.quantities.quantity`): the step record and the log are derived from them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnnav.config import ExperimentConfig
from cnnav.model.behaviours import BEHAVIOURS, behaviour_rotations, final_action
from cnnav.model.policies import Policy
from cnnav.model.rdcnn import STIMULUS_NAMES, Settler, initial_conditions, settler_for
from cnnav.model.reward import COMPONENT_SN, Reward, reading_reward, worst_component
from cnnav.model.selection import (
    PatternState,
    PatternVector,
    decay_sigma,
    efferent_update,
    exploration_noise,
    update_baseline,
)
from cnnav.model.sensing import (
    FED_SNS,
    N_STIMULI,
    afferent_update,
    initial_theta,
    lattice_inputs,
    sn_outputs,
)
from cnnav.model.stimuli import stimuli
from cnnav.modelfile import ModelFile, SensingState
from cnnav.quantities import quantity, unlogged
from cnnav.robot.interface import Action, Reading

_ZERO3 = np.zeros(3)
#: names of the weights k, the noise g and the behaviour rotations A (o, a, p)
_WEIGHTS = tuple(BEHAVIOURS)


@dataclass(frozen=True, slots=True)
class Decision:
    """What the controller decided for one reading (before the action)."""

    stimuli: tuple[float, ...] = quantity("scaled stimulus {item} in [-1, 1]",
                                          key="stim_{item}", items=STIMULUS_NAMES)
    sn: tuple[float, ...] = quantity("sensing-neuron output of cell {item}", "state",
                                     key="sn_{item}", items=STIMULUS_NAMES)
    code: int = quantity("RD-CNN pattern code (16 bits)")
    new_pattern: bool = quantity("the pattern was first seen at this action")
    settled: bool = quantity("the RD-CNN settled before t_max")
    settle_time: float = quantity("RD-CNN settle time", "time units of Eq. 1")
    k: tuple[float, float, float] = quantity("weight k_{item} used", "dimensionless",
                                             key="k_{item}", items=_WEIGHTS)
    noise: tuple[float, float, float] = quantity("exploration noise g_{item} added to k_{item}",
                                                 "dimensionless", key="g_{item}", items=_WEIGHTS)
    sigma: float = quantity("exploration std of the pattern when used", "weight")
    rotations: tuple[float, float, float] = quantity("rotation A_{item} of behaviour {item}",
                                                     "deg", key="a_{item}", items=_WEIGHTS)
    action: Action = quantity("the action to execute: A_F, then the forward move")
    entry: PatternState = unlogged("the pattern-vector entry chosen (observe updates it)")


@dataclass(frozen=True, slots=True)
class Outcome:
    """What the controller made of the reading after the action."""

    reward: Reward = quantity("RF(t) and its terms")
    drf: float = quantity("DRF = RF(t) - RF(t-1)")
    efferent: bool = quantity("the motor map moved k (DRF > b_q)")
    afferent: str | None = quantity("reward component (o, F, L, R, p) whose SN was perturbed; "
                                    "absent if none")


class Controller:
    """Representation layer, basic behaviours and motivation of one robot.

    Inputs : a :class:`~cnnav.robot.interface.Reading` per step.
    Outputs: :meth:`decide` -> :class:`Decision` (its :class:`~cnnav.robot.interface.Action`:
             the rotation A_F [deg], then ``behaviours.forward_m`` [m]); :meth:`observe` ->
             :class:`Outcome` (reward, learning).
    State  : ``theta`` (6, bins) SN steps, ``m`` afferent noise width, ``patterns``,
             ``prev_rotation`` A_F(t-1) [deg], ``prev_reward`` RF(t-1), ``step``; from
             ``policy.model`` if it has one, else identity SNs and an empty pattern vector.
    ``learning=True`` (only for a policy that ``learns``) adds exploration noise and applies
    the efferent and afferent updates. ``sensing.inputs: two_obstacle`` feeds only the L and
    R SN outputs to the lattice (the other stimulus cells start at 0) and perturbs only
    those two SNs: the worst component is chosen among L and R (paper §2.3.2, Fig. 3(b)). All randomness comes from ``rng``, the run's one
    generator.
    """

    def __init__(self, config: ExperimentConfig, rng: np.random.Generator, policy: Policy,
                 learning: bool = False, settler: Settler | None = None):
        if learning and not policy.learns:
            raise ValueError(f"the {policy.name} policy does not learn")
        self.config = config
        self.rng = rng
        self.policy = policy
        self.learning = learning
        self.settle = settler or settler_for(config.rdcnn)
        #: the SNs that reach the lattice, and the reward components whose SN afferent
        #: learning may perturb (None: all)
        self.fed = FED_SNS[config.sensing.inputs]
        self.components = (None if len(self.fed) == N_STIMULI else
                           tuple(c for c, k in COMPONENT_SN.items() if k in self.fed))
        model = policy.model
        if model is not None:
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

    # -- the loop's stages ------------------------------------------------------------------
    def start(self, reading: Reading, prev_rotation_deg: float = 0.0) -> None:
        """Begin an episode at ``reading``: no previous rotation (or, going on with a run,
        its last one [deg]), RF(0) from the reading."""
        self.prev_rotation = prev_rotation_deg
        self.prev_reward = self._reward(prev_rotation_deg, reading)

    def decide(self, reading: Reading) -> Decision:
        """Perceive (stimuli -> SN -> RD-CNN pattern), select weights, combine behaviours."""
        cfg = self.config
        st = stimuli(reading, self.prev_rotation, cfg)
        sn = sn_outputs(st, self.theta)
        if self.components is not None:
            sn = lattice_inputs(sn, self.fed)
        x1, x2 = initial_conditions(sn, self.rng, cfg.rdcnn.x2_init)
        res = self.settle.code(x1, x2)
        code = int(res.codes)
        entry, new = self.patterns.get_or_create(code, self.step, cfg.learning.sigma0, self.rng)
        k = self.policy.weights(entry)
        g = exploration_noise(entry.sigma, self.rng) if self.learning else _ZERO3
        rotations = behaviour_rotations(reading, self.prev_rotation, cfg.behaviours,
                                        cfg.robot.sonar)
        a_f = final_action((k + g).tolist(), rotations, cfg.behaviours.max_turn_deg)
        return Decision(st, tuple(sn), code, new, bool(res.settled),
                        float(res.time), tuple(k.tolist()), tuple(g.tolist()),
                        float(entry.sigma), rotations,
                        Action(a_f, cfg.behaviours.forward_m), entry)

    def observe(self, decision: Decision, after: Reading) -> Outcome:
        """Reward the action; while learning, update the motor map and the sensing neurons."""
        a_f = decision.action.rotation_deg
        rw = self._reward(a_f, after)
        drf = rw.rf - self.prev_reward.rf
        entry = decision.entry
        moved, afferent = False, None
        if self.learning:
            entry.k, moved = efferent_update(entry.k, np.array(decision.noise), drf, entry.b,
                                             self.config.learning)
            entry.sigma = decay_sigma(entry.sigma, self.config.learning)
            entry.b = update_baseline(entry.b, drf, self.config.learning)
            if drf < 0:
                afferent = worst_component(rw, self.prev_reward, self.config.reward,
                                           self.components)
                sn = COMPONENT_SN[afferent]
                self.theta = afferent_update(self.theta, sn, decision.stimuli[sn], self.m,
                                             self.config.sensing, self.rng)
            self.m *= self.config.sensing.aging
        entry.count += 1
        entry.last_step = self.step
        self.prev_rotation = a_f
        self.prev_reward = rw
        self.step += 1
        return Outcome(rw, drf, moved, afferent)

    # -- helpers ----------------------------------------------------------------------------
    def _reward(self, rotation_deg: float, reading: Reading) -> Reward:
        return reading_reward(rotation_deg, reading, self.config)

    def model(self) -> ModelFile:
        """The learned state as a model file."""
        return ModelFile(
            config_digest=self.config.model_digest(),
            sensing=SensingState(theta=tuple(tuple(float(v) for v in row) for row in self.theta),
                                 m=float(self.m)),
            patterns=self.patterns.entries(),
        )
