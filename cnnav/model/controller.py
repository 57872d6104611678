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
from cnnav.model.behaviours import BEHAVIOURS, behaviour_rotations, bumper_escape, final_action
from cnnav.model.policies import Policy
from cnnav.model.rdcnn import STIMULUS_NAMES, Settler, initial_conditions, settler_for
from cnnav.model.reward import (
    COMPONENT_SN,
    Reward,
    TaskGround,
    reading_reward,
    reading_task_reward,
    worst_component,
)
from cnnav.model.selection import (
    PatternState,
    PatternVector,
    decay_sigma,
    efferent_update,
    exploration_noise,
    phase_update,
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
    phase: float = quantity("action phase phi_q of the pattern added to A_F", "deg",
                            key="action_phase")
    phase_noise: float = quantity("exploration noise added to the action phase", "deg",
                                  key="action_phase_noise")
    action: Action = quantity("the action to execute: A_F, then the forward move")
    reflex: bool = quantity("the bumper reflex drove the action (the weights unused, nothing "
                            "learned)")
    entry: PatternState = unlogged("the pattern-vector entry chosen (observe updates it)")


@dataclass(frozen=True, slots=True)
class Outcome:
    """What the controller made of the reading after the action."""

    reward: Reward = quantity("RF(t) and its terms")
    drf: float = quantity("DRF = RF(t) - RF(t-1)")
    efferent: bool = quantity("the motor map moved k (its signal > b_q: DRF, or the task "
                              "reward with learning.signal task)")
    afferent: str | None = quantity("reward component (o, F, L, R, p) whose SN was perturbed; "
                                    "absent if none")
    task: float | None = quantity("the task reward of the action (learning.signal: task, "
                                  "what the motor map then learns from); absent otherwise",
                                  key="task_reward", default=None)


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
    the efferent and afferent updates; an action the bumper reflex drives
    (:func:`~cnnav.model.behaviours.bumper_escape`) has neither: the pattern did not choose it. ``sensing.inputs: two_obstacle`` feeds only the L and
    R SN outputs to the lattice (the other stimulus cells start at 0) and perturbs only
    those two SNs: the worst component is chosen among L and R (paper §2.3.2, Fig. 3(b)). All randomness comes from ``rng``, the run's one
    generator.
    ``learning.signal: task`` puts the task reward (:func:`~cnnav.model.reward.task_reward`)
    where the paper has DRF: Eq. 5's test against b_q, b_q's running mean and the afferent
    rule's "unsuccessful" (the SN it perturbs is still the RF component that fell most);
    its ground truth, the geodesic progress to the target, is ``task``'s (the arena's:
    :class:`cnnav.robot.geodesic.GeodesicField`).
    """

    def __init__(self, config: ExperimentConfig, rng: np.random.Generator, policy: Policy,
                 learning: bool = False, settler: Settler | None = None,
                 task: TaskGround | None = None):
        if learning and not policy.learns:
            raise ValueError(f"the {policy.name} policy does not learn")
        if learning and config.learning.signal == "task" and task is None:
            raise ValueError("learning.signal task needs the task reward's ground truth (task=)")
        #: the task reward's ground truth (None: the task reward is not computed)
        self.task = task if config.learning.signal == "task" else None
        self._before: Reading | None = None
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
        #: the last action was the bumper reflex's (the next escape turns the same way)
        self.prev_reflex = False
        self.prev_reward: Reward | None = None
        self.step = 0

    # -- the loop's stages ------------------------------------------------------------------
    def start(self, reading: Reading, prev_rotation_deg: float = 0.0,
              prev_reflex: bool = False) -> None:
        """Begin an episode at ``reading``: no previous rotation (or, going on with a run,
        its last one [deg], and whether the bumper reflex drove it), RF(0) from the
        reading."""
        self.prev_rotation = prev_rotation_deg
        self.prev_reflex = prev_reflex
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
        self._before = reading
        phase_deg = cfg.learning.phase_deg
        entry, new = self.patterns.get_or_create(code, self.step, cfg.learning.sigma0, self.rng,
                                                 phase_deg)
        k = self.policy.weights(entry, reading)
        rotations = behaviour_rotations(reading, self.prev_rotation, cfg.behaviours,
                                        cfg.robot.sonar)
        escape = bumper_escape(reading.bumpers, reading.d_left, reading.d_right,
                               cfg.behaviours.bumper, cfg.robot.bumpers.segments,
                               self.prev_rotation if self.prev_reflex else None,
                               reading.turned_deg, self._moved_frac(reading))
        phase, g_phase = self.policy.phase(entry), 0.0
        forward = cfg.behaviours.forward_m
        if escape is not None:  # the reflex drives: back off and turn, no modulation
            g, (a_f, back), forward = _ZERO3, escape, 0.0
        else:
            g = exploration_noise(entry.sigma, self.rng) if self.learning else _ZERO3
            if self.learning and phase_deg > 0:
                g_phase = float(self.rng.normal(0.0, entry.sigma * phase_deg))
            a_f = final_action((k + g).tolist(), rotations, cfg.behaviours.max_turn_deg,
                               phase + g_phase)
            back = 0.0
        return Decision(stimuli=st, sn=tuple(sn), code=code, new_pattern=new,
                        settled=bool(res.settled), settle_time=float(res.time),
                        k=tuple(k.tolist()), noise=tuple(g.tolist()), sigma=float(entry.sigma),
                        rotations=rotations, phase=phase, phase_noise=g_phase,
                        action=Action(a_f, forward, back),
                        reflex=escape is not None, entry=entry)

    def observe(self, decision: Decision, after: Reading) -> Outcome:
        """Reward the action; while learning, update the motor map and the sensing neurons."""
        a_f = decision.action.rotation_deg
        rw = self._reward(a_f, after)
        drf = rw.rf - self.prev_reward.rf
        task = (None if self.task is None else
                reading_task_reward(self._before, after, self.task, self.config.reward.task))
        signal = drf if task is None else task  # what the motor map learns from
        entry = decision.entry
        moved, afferent = False, None
        if self.learning and not decision.reflex:
            lc = self.config.learning
            b = entry.b
            entry.k, moved = efferent_update(entry.k, np.array(decision.noise), signal, b, lc)
            if lc.phase_deg > 0:
                entry.phase = phase_update(entry.phase, lc.eps * decision.phase_noise, signal,
                                           b, self.config.behaviours.max_turn_deg)
            entry.sigma = decay_sigma(entry.sigma, lc)
            entry.b = update_baseline(entry.b, signal, lc)
            if signal < (b if self.config.sensing.afferent == "below_baseline" else 0.0):
                afferent = worst_component(rw, self.prev_reward, self.config.reward,
                                           self.components)
                sn = COMPONENT_SN[afferent]
                self.theta = afferent_update(self.theta, sn, decision.stimuli[sn], self.m,
                                             self.config.sensing, self.rng)
        if self.learning:
            self.m *= self.config.sensing.aging
        entry.count += 1
        entry.last_step = self.step
        self.prev_rotation = a_f
        self.prev_reflex = decision.reflex
        self.prev_reward = rw
        self.step += 1
        return Outcome(rw, drf, moved, afferent, task)

    # -- helpers ----------------------------------------------------------------------------
    def _moved_frac(self, reading: Reading) -> float:
        """The share of the last action's commanded forward move that it drove: a modulated
        action commands ``behaviours.forward_m``, an escape none (0: stopped)."""
        return 0.0 if self.prev_reflex else reading.moved_m / self.config.behaviours.forward_m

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
