"""Learning diagnostics: what a researcher needs to judge a learning run, as pure functions of
its learning curves (:class:`~cnnav.recording.curves.Curves`) and its final model
(:class:`~cnnav.modelfile.ModelFile`).

* per block of 1,000 actions: the targets found, the actions in contact with a wall or an
  obstacle (``Curves.collided``; their fraction is ``in_contact_rate``, a later count of
  contact events can sit beside it) and the mean sigma of the patterns used;
* over the run: the distribution of the k sums ``k_o + k_a + k_p`` of the final model's
  patterns, weighted by their use counts (quantiles over uses and a histogram), and of the
  pattern use counts (how many patterns, how many used fewer than ``rare`` times, quantiles
  and a histogram).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass

import numpy as np

from cnnav.modelfile import ModelFile
from cnnav.quantities import counted
from cnnav.recording.curves import Curves

#: the quantiles reported [fraction]
QUANTILES = (0.1, 0.25, 0.5, 0.75, 0.9)
#: histogram bin edges of the k sums [weight] (each k in [0, 1], so the sum in [0, 3])
K_SUM_EDGES = tuple(round(0.1 * i, 10) for i in range(31))
#: histogram bin edges of the use counts [uses]; the last bin is open above
USE_COUNT_EDGES = (1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000)


@dataclass(frozen=True)
class Block:
    """One block of consecutive actions (the last may be short).

    start              : step of its first action [action]
    actions            : actions in the block [count]
    targets            : targets found in the block [count]
    in_contact_actions : actions that ended in contact with a wall or obstacle [count]
    in_contact_rate    : in_contact_actions / actions [fraction]
    mean_sigma         : mean exploration std of the patterns used, at their use [weight]
    contact_events     : new contacts, the paper's collisions (docs/collisions.md) [count]
    """

    start: int
    actions: int
    targets: int
    in_contact_actions: int
    in_contact_rate: float
    mean_sigma: float
    contact_events: int | None = None


@dataclass(frozen=True)
class Distribution:
    """A distribution: ``n`` values (or uses), mean, min, max, ``quantiles`` (at
    :data:`QUANTILES`), and a histogram: ``counts[i]`` values in ``[edges[i], edges[i+1])``
    (the last bin also holds everything above). Empty: n = 0 and None statistics."""

    n: int
    mean: float | None
    min: float | None
    max: float | None
    quantiles: tuple[float, ...] | None
    edges: tuple[float, ...]
    counts: tuple[int, ...]

    @property
    def median(self) -> float | None:
        return None if self.quantiles is None else self.quantiles[QUANTILES.index(0.5)]


@dataclass(frozen=True)
class LearningDiagnostics:
    """Diagnostics of one learning run (see the module doc).

    actions, targets : of the run [count]
    blocks           : per block of ``block`` actions
    k_sum            : k_o + k_a + k_p of the final patterns, one value per use [weight]
    use_counts       : uses per pattern of the final model [uses]
    patterns         : patterns in the final model [count]
    rare             : the threshold of ``patterns_rare`` [uses]
    patterns_rare    : patterns used fewer than ``rare`` times [count]
    """

    block: int
    actions: int
    targets: int
    blocks: tuple[Block, ...]
    k_sum: Distribution
    use_counts: Distribution
    patterns: int
    rare: int
    patterns_rare: int

    @property
    def last_in_contact_rate(self) -> float | None:
        """The in-contact rate of the last block [fraction] (None before any action)."""
        return self.blocks[-1].in_contact_rate if self.blocks else None

    @property
    def final_mean_sigma(self) -> float | None:
        """The mean sigma of the patterns used in the last block [weight]."""
        return self.blocks[-1].mean_sigma if self.blocks else None

    def digest(self) -> str:
        """One line for the terminal."""
        if not self.blocks:
            return f"diagnostics: no action, {counted(self.patterns, 'pattern')}"
        last = self.blocks[-1]
        med = self.k_sum.median
        last_actions = "action" if last.actions == 1 else f"{last.actions} actions"
        return (f"diagnostics: {counted(self.targets, 'target')}, in contact "
                f"{100 * last.in_contact_rate:.1f} % of the last {last_actions}, final mean "
                f"sigma {last.mean_sigma:.3g}, {counted(self.patterns, 'pattern')} "
                f"({self.patterns_rare} used < {self.rare} times), "
                f"median k sum {'-' if med is None else f'{med:.3g}'}")

    def to_json(self) -> dict:
        """Plain JSON types (lists for tuples), as json.loads reads them back."""
        return json.loads(json.dumps(asdict(self)))

    @classmethod
    def from_json(cls, d: dict) -> LearningDiagnostics:
        def dist(x):
            q = x["quantiles"]
            return Distribution(n=x["n"], mean=x["mean"], min=x["min"], max=x["max"],
                                quantiles=None if q is None else tuple(q),
                                edges=tuple(x["edges"]), counts=tuple(x["counts"]))

        return cls(block=d["block"], actions=d["actions"], targets=d["targets"],
                   blocks=tuple(Block(**b) for b in d["blocks"]), k_sum=dist(d["k_sum"]),
                   use_counts=dist(d["use_counts"]), patterns=d["patterns"], rare=d["rare"],
                   patterns_rare=d["patterns_rare"])


def blocks(c: Curves, width: int = 1000) -> tuple[Block, ...]:
    """The curves in consecutive blocks of ``width`` actions (the last may be short)."""
    if width < 1:
        raise ValueError("a block needs at least one action")
    w = c.windows(width)
    return tuple(
        Block(start=int(w["start"][i]), actions=int(w["actions"][i]),
              targets=int(w["targets"][i]), in_contact_actions=int(w["contact_actions"][i]),
              in_contact_rate=int(w["contact_actions"][i]) / int(w["actions"][i]),
              mean_sigma=float(w["mean_sigma"][i]), contact_events=int(w["collisions"][i]))
        for i in range(len(w["start"])))


def distribution(values, edges, weights=None) -> Distribution:
    """:class:`Distribution` of ``values``, each counted ``weights`` times (integers >= 0;
    default once): the statistics are over the repeated values."""
    v = np.asarray(values, dtype=np.float64)
    if weights is not None:
        v = np.repeat(v, np.asarray(weights, dtype=np.int64))
    e = np.asarray(edges, dtype=np.float64)
    # the last bin is open above (values beyond the last edge land in it)
    idx = np.clip(np.searchsorted(e, v, side="right") - 1, 0, len(e) - 2) if v.size else v
    counts = np.bincount(np.asarray(idx, dtype=np.int64), minlength=len(e) - 1)
    if v.size == 0:
        return Distribution(0, None, None, None, None, tuple(float(x) for x in e),
                            tuple(int(x) for x in counts))
    return Distribution(n=int(v.size), mean=float(v.mean()), min=float(v.min()),
                        max=float(v.max()),
                        quantiles=tuple(float(x) for x in np.quantile(v, QUANTILES)),
                        edges=tuple(float(x) for x in e), counts=tuple(int(x) for x in counts))


def learning_diagnostics(c: Curves, model: ModelFile, block: int = 1000,
                         rare: int = 20) -> LearningDiagnostics:
    """The diagnostics of a learning run from its curves and its final model."""
    k_sums = [sum(p.k) for p in model.patterns]
    uses = [p.count for p in model.patterns]
    return LearningDiagnostics(
        block=block, actions=len(c.step), targets=int(c.found.sum()), blocks=blocks(c, block),
        k_sum=distribution(k_sums, K_SUM_EDGES, weights=uses),
        use_counts=distribution(uses, USE_COUNT_EDGES),
        patterns=len(model.patterns), rare=rare,
        patterns_rare=sum(1 for u in uses if u < rare))
