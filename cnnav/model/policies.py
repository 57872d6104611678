"""Policies (SPEC §5, paper §4.3): how the controller weighs its behaviours for a pattern.

The controller perceives a pattern and looks up (or creates, with random simplex weights) its
entry in the pattern vector; the policy gives the weights k = (k_o, k_a, k_p) it uses for that
entry, says whether it may learn and what learned state the controller starts from:

  ``learned`` -- :class:`LearnedPolicy`: the entry's own k; starts from a model's pattern
                 vector and sensing neurons (or from nothing, to learn); the one that learns;
  ``learned-task`` -- :class:`LearnedTaskPolicy`: the same, for a model learned with
                 ``learning.signal: task`` (the motor map learning from the task reward; a
                 compare column of its own, ``--baselines learned-task``);
  ``fixed``   -- :class:`FixedPolicy`: K_o, K_a, K_p of the config for every pattern (the
                 architecture without the RD-CNN's modulation);
  ``random``  -- :class:`RandomPolicy`: the entry's k, fresh simplex-random per pattern,
                 identity sensing neurons, no learning (the architecture at the start of
                 learning);
  ``ceiling`` -- :class:`CeilingPolicy`: k from a table indexed by the stimuli themselves
                 (:mod:`cnnav.model.ceiling`), no RD-CNN, no learning: what a search over
                 that family of modulations found (``cnnav ceiling``), to measure the
                 motor map against;
  ``oracle``  -- :class:`OraclePolicy`: the same, with a table searched in the test arena
                 itself (``compare --oracle``).

:data:`POLICIES` maps each name to its class; :func:`make_policy` builds one by name.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np

from cnnav.config import ExperimentConfig
from cnnav.model.ceiling import reading_context
from cnnav.model.selection import PatternState
from cnnav.modelfile import CeilingFile, ModelFile
from cnnav.robot.interface import Reading


class Policy(Protocol):
    """The weights of the behaviours for a pattern entry.

    ``name``: the registry name; ``learns``: the controller may run it with ``learning=True``
    (exploration noise, motor-map and sensing-neuron updates); ``uses_model``: it is meant to
    start from a learned model (a test of it needs one); ``uses_ceiling``: it needs a ceiling
    table (:class:`~cnnav.modelfile.CeilingFile`); ``model``: the learned state the
    controller starts from (None: identity sensing neurons, an empty pattern vector).
    """

    name: ClassVar[str]
    learns: ClassVar[bool]
    uses_model: ClassVar[bool]
    uses_ceiling: ClassVar[bool]

    @property
    def model(self) -> ModelFile | None: ...

    def weights(self, entry: PatternState, reading: Reading) -> np.ndarray:
        """k = (k_o, k_a, k_p) [dimensionless] for the pattern of ``entry``, perceived in
        ``reading`` (a policy without the RD-CNN reads its sensors instead)."""
        ...

    def phase(self, entry: PatternState) -> float:
        """The action phase added to A_F for the pattern of ``entry`` [deg]
        (``learning.phase_deg``; 0 for the policies without patterns' own actions)."""
        ...


@dataclass(frozen=True)
class LearnedPolicy:
    """The pattern vector's own weights, from ``model`` (or learned from scratch)."""

    model: ModelFile | None = None
    name: ClassVar[str] = "learned"
    learns: ClassVar[bool] = True
    uses_model: ClassVar[bool] = True
    uses_ceiling: ClassVar[bool] = False

    def weights(self, entry: PatternState, reading: Reading) -> np.ndarray:
        return entry.k

    def phase(self, entry: PatternState) -> float:
        return entry.phase

    @classmethod
    def from_config(cls, config: ExperimentConfig, model: ModelFile | None) -> LearnedPolicy:
        return cls(model)


@dataclass(frozen=True)
class LearnedTaskPolicy(LearnedPolicy):
    """The pattern vector's own weights of a model learned from the task reward
    (``learning.signal: task``): what the motor map makes of the deep-RL baselines' reward."""

    name: ClassVar[str] = "learned-task"


@dataclass(frozen=True, eq=False)
class FixedPolicy:
    """The same weights ``k`` (k_o, k_a, k_p) for every pattern; no model, no learning."""

    k: np.ndarray
    name: ClassVar[str] = "fixed"
    learns: ClassVar[bool] = False
    uses_model: ClassVar[bool] = False
    uses_ceiling: ClassVar[bool] = False
    model: ClassVar[None] = None

    def weights(self, entry: PatternState, reading: Reading) -> np.ndarray:
        return self.k

    def phase(self, entry: PatternState) -> float:
        return 0.0

    @classmethod
    def from_config(cls, config: ExperimentConfig, model: ModelFile | None) -> FixedPolicy:
        f = config.behaviours.fixed
        return cls(np.array([f.k_o, f.k_a, f.k_p]))


@dataclass(frozen=True)
class RandomPolicy:
    """Each pattern's fresh simplex-random weights; no model, no learning."""

    name: ClassVar[str] = "random"
    learns: ClassVar[bool] = False
    uses_model: ClassVar[bool] = False
    uses_ceiling: ClassVar[bool] = False
    model: ClassVar[None] = None

    def weights(self, entry: PatternState, reading: Reading) -> np.ndarray:
        return entry.k

    def phase(self, entry: PatternState) -> float:
        return entry.phase

    @classmethod
    def from_config(cls, config: ExperimentConfig, model: ModelFile | None) -> RandomPolicy:
        return cls()


@dataclass(frozen=True, eq=False)
class CeilingPolicy:
    """The weights of the reading's context in a ceiling table (:mod:`cnnav.model.ceiling`);
    identity sensing neurons and no learning (the pattern vector only records the patterns,
    as for the fixed policy)."""

    table: CeilingFile
    name: ClassVar[str] = "ceiling"
    learns: ClassVar[bool] = False
    uses_model: ClassVar[bool] = False
    uses_ceiling: ClassVar[bool] = True
    model: ClassVar[None] = None

    def __post_init__(self):
        object.__setattr__(self, "_k", [np.array(row, dtype=np.float64) for row in self.table.k])

    def weights(self, entry: PatternState, reading: Reading) -> np.ndarray:
        return self._k[reading_context(reading, self.table.front_m, self.table.phase_deg)]

    def phase(self, entry: PatternState) -> float:
        return 0.0

    @classmethod
    def from_config(cls, config: ExperimentConfig, model: CeilingFile | None) -> CeilingPolicy:
        if not isinstance(model, CeilingFile):
            raise ValueError("the ceiling policy needs a ceiling table (cnnav ceiling)")
        return cls(model)


@dataclass(frozen=True, eq=False)
class OraclePolicy(CeilingPolicy):
    """A ceiling table searched in the arena it is tested in (``cnnav compare --oracle``):
    the upper bound of the family there, beside the ceiling searched in the learning arena."""

    name: ClassVar[str] = "oracle"


#: name -> policy class
POLICIES: dict[str, type[LearnedPolicy] | type[FixedPolicy] | type[RandomPolicy]
               | type[CeilingPolicy]] = {
    p.name: p for p in (LearnedPolicy, LearnedTaskPolicy, FixedPolicy, RandomPolicy,
                        CeilingPolicy, OraclePolicy)
}


def make_policy(name: str, config: ExperimentConfig,
                model: ModelFile | CeilingFile | None = None) -> Policy:
    """The policy ``name`` of :data:`POLICIES` for ``config``. ``model``: the learned state,
    for the policies that start from one (``uses_model``), or the ceiling table
    (``uses_ceiling``); the others start fresh and ignore it."""
    try:
        cls = POLICIES[name]
    except KeyError:
        raise ValueError(f"unknown policy {name!r}; expected one of {tuple(POLICIES)}") from None
    return cls.from_config(config, model)
