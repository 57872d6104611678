"""Policies (SPEC §5, paper §4.3): how the controller weighs its behaviours for a pattern.

The controller perceives a pattern and looks up (or creates, with random simplex weights) its
entry in the pattern vector; the policy gives the weights k = (k_o, k_a, k_p) it uses for that
entry, says whether it may learn and what learned state the controller starts from:

  ``learned`` -- :class:`LearnedPolicy`: the entry's own k; starts from a model's pattern
                 vector and sensing neurons (or from nothing, to learn); the one that learns;
  ``fixed``   -- :class:`FixedPolicy`: K_o, K_a, K_p of the config for every pattern (the
                 architecture without the RD-CNN's modulation);
  ``random``  -- :class:`RandomPolicy`: the entry's k, fresh simplex-random per pattern,
                 identity sensing neurons, no learning (the architecture at the start of
                 learning).

:data:`POLICIES` maps each name to its class; :func:`make_policy` builds one by name.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np

from cnnav.config import ExperimentConfig
from cnnav.model.selection import PatternState
from cnnav.modelfile import ModelFile


class Policy(Protocol):
    """The weights of the behaviours for a pattern entry.

    ``name``: the registry name; ``learns``: the controller may run it with ``learning=True``
    (exploration noise, motor-map and sensing-neuron updates); ``uses_model``: it is meant to
    start from a learned model (a test of it needs one); ``model``: the learned state the
    controller starts from (None: identity sensing neurons, an empty pattern vector).
    """

    name: ClassVar[str]
    learns: ClassVar[bool]
    uses_model: ClassVar[bool]

    @property
    def model(self) -> ModelFile | None: ...

    def weights(self, entry: PatternState) -> np.ndarray:
        """k = (k_o, k_a, k_p) [dimensionless] for the pattern of ``entry``."""
        ...


@dataclass(frozen=True)
class LearnedPolicy:
    """The pattern vector's own weights, from ``model`` (or learned from scratch)."""

    model: ModelFile | None = None
    name: ClassVar[str] = "learned"
    learns: ClassVar[bool] = True
    uses_model: ClassVar[bool] = True

    def weights(self, entry: PatternState) -> np.ndarray:
        return entry.k

    @classmethod
    def from_config(cls, config: ExperimentConfig, model: ModelFile | None) -> LearnedPolicy:
        return cls(model)


@dataclass(frozen=True, eq=False)
class FixedPolicy:
    """The same weights ``k`` (k_o, k_a, k_p) for every pattern; no model, no learning."""

    k: np.ndarray
    name: ClassVar[str] = "fixed"
    learns: ClassVar[bool] = False
    uses_model: ClassVar[bool] = False
    model: ClassVar[None] = None

    def weights(self, entry: PatternState) -> np.ndarray:
        return self.k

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
    model: ClassVar[None] = None

    def weights(self, entry: PatternState) -> np.ndarray:
        return entry.k

    @classmethod
    def from_config(cls, config: ExperimentConfig, model: ModelFile | None) -> RandomPolicy:
        return cls()


#: name -> policy class
POLICIES: dict[str, type[LearnedPolicy] | type[FixedPolicy] | type[RandomPolicy]] = {
    p.name: p for p in (LearnedPolicy, FixedPolicy, RandomPolicy)
}


def make_policy(name: str, config: ExperimentConfig, model: ModelFile | None = None) -> Policy:
    """The policy ``name`` of :data:`POLICIES` for ``config``. ``model``: the learned state, for
    the policies that start from one (``uses_model``); the others start fresh and ignore it."""
    try:
        cls = POLICIES[name]
    except KeyError:
        raise ValueError(f"unknown policy {name!r}; expected one of {tuple(POLICIES)}") from None
    return cls.from_config(config, model)
