"""The paper's evaluation arithmetic (§4.3, Tables 2-4) and the statistics over seeds.

Improvement (Tables 2-3): for each sequence, with respect to the worst case among the
policies, ``100 (worst - value) / worst`` (so the worst policy scores 0). Over several seeds
cnnav reports the mean with a 95 % confidence interval (Student t, n - 1 degrees of freedom).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

POLICY_ORDER = ("random", "fixed", "learned")
#: the deep-RL baselines a compare may add (``--baselines``), after the paper's policies
BASELINE_ORDER = ("ppo",)
#: every policy a compare table may hold, in column order
COMPARED_ORDER = POLICY_ORDER + BASELINE_ORDER

#: the paper's Tables 2-4 (simulation) for side-by-side display
PAPER_TABLE2 = {  # actions to retrieve all six targets
    "P0": {"random": 587, "fixed": 256, "learned": 146},
    "P1": {"random": 455, "fixed": 303, "learned": 299},
    "P2": {"random": 297, "fixed": 287, "learned": 231},
    "P3": {"random": 574, "fixed": 524, "learned": 418},
}
PAPER_TABLE3 = {  # collisions
    "P0": {"random": 55, "fixed": 35, "learned": 20},
    "P1": {"random": 93, "fixed": 65, "learned": 32},
    "P2": {"random": 44, "fixed": 46, "learned": 26},
    "P3": {"random": 89, "fixed": 120, "learned": 58},
}
PAPER_TABLE4 = {  # second arena, ten initial headings: (mean, std)
    "steps": {"fixed": (170.0, 9.0), "learned": (62.3, 3.0)},
    "collisions": {"fixed": (15.7, 1.5), "learned": (2.3, 1.0)},
}


def improvement(values: dict[str, float], reference=None) -> dict[str, float]:
    """Improvement [%] of each policy with respect to the worst (largest) value among the
    ``reference`` policies present (default: all), so that a baseline added to a table
    leaves the paper's policies' improvements as they were (its own may be negative)."""
    ref = [v for k, v in values.items() if reference is None or k in reference]
    worst = max(ref or values.values())
    if worst <= 0:
        return {k: 0.0 for k in values}
    return {k: 100.0 * (worst - v) / worst for k, v in values.items()}


@dataclass(frozen=True)
class Stat:
    """Mean, sample standard deviation and 95 % CI half-width of n values; the standard
    deviation and the CI are undefined (None) for fewer than two values, the mean (NaN) for
    none."""

    mean: float
    std: float | None
    ci95: float | None
    n: int

    def text(self, digits: int = 1) -> str:
        if self.n <= 1 or self.ci95 is None:
            return f"{self.mean:.{digits}f}"
        return f"{self.mean:.{digits}f} ± {self.ci95:.{digits}f}"

    def as_dict(self) -> dict:
        """The stats for JSON: undefined ones (no value, one value) as None."""
        mean = self.mean if math.isfinite(self.mean) else None
        return {"mean": mean, "std": self.std, "ci95": self.ci95, "n": self.n}


def t_quantile_975(dof: int) -> float:
    """Two-sided 95 % Student-t quantile for ``dof`` degrees of freedom."""
    from scipy.stats import t

    return float(t.ppf(0.975, dof))


def stat(values) -> Stat:
    a = np.asarray(list(values), dtype=np.float64)
    n = len(a)
    if n == 0:
        return Stat(math.nan, None, None, 0)
    mean = float(a.mean())
    if n == 1:
        return Stat(mean, None, None, 1)
    std = float(a.std(ddof=1))
    return Stat(mean, std, t_quantile_975(n - 1) * std / math.sqrt(n), n)
