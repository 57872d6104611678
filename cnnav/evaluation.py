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
#: the bounds a compare may add, after the paper's policies: the ceiling table searched in the
#: learning arena (``ceiling.table``) and, with ``--oracle``, the one searched in each heading
#: table's own arena (Tables 4-5 only)
BOUND_ORDER = ("ceiling", "oracle")
#: the motor map learning from the task reward (``--baselines learned-task``)
MOTOR_MAP_BASELINES = ("learned-task",)
#: the deep-RL baselines (Stable-Baselines3, :mod:`cnnav.rl.baseline`): SAC and PPO with the
#: config's reward (default: the task reward), with DRF, with the reflex weights as their
#: action (the paper's action space), and SAC with the true pose and target position in its
#: observation (an upper bound)
SB3_BASELINES = ("sac", "sac-drf", "sac-weights", "sac-pose", "ppo", "ppo-drf", "ppo-weights")
#: the suffix of a deep-RL baseline's column played with actions sampled from its policy
STOCHASTIC = "-stoch"
#: the baselines a compare may add (``--baselines``), after the bounds: each deep-RL one
#: played deterministically and, its NAME-stoch column, stochastically
BASELINE_ORDER = MOTOR_MAP_BASELINES + tuple(c for b in SB3_BASELINES
                                             for c in (b, b + STOCHASTIC))
#: every policy a compare table may hold, in column order
COMPARED_ORDER = POLICY_ORDER + BOUND_ORDER + BASELINE_ORDER
#: column titles of the deep-RL baselines (their -stoch columns: " stoch." added)
_SB3_LABELS = {"sac": "SAC", "sac-drf": "SAC DRF", "sac-weights": "SAC k-action",
               "sac-pose": "SAC + pose (upper bound)", "ppo": "PPO", "ppo-drf": "PPO DRF",
               "ppo-weights": "PPO k-action"}
#: column titles of the policies, bounds and baselines
LABELS = {"random": "Random", "fixed": "Fixed", "learned": "Learned", "ceiling": "Ceiling",
          "oracle": "Oracle", "learned-task": "Learned (task)", **_SB3_LABELS,
          **{k + STOCHASTIC: v + " stoch." for k, v in _SB3_LABELS.items()}}
assert set(LABELS) == set(COMPARED_ORDER)

#: the learners of a 2 x 2 of learner and reward: column -> (learner, reward); a column
#: whose reward follows the config (learned: learning.signal; sac: baseline.reward) says so
#: with None
LEARNER_REWARD = {"learned": ("motor map", None), "learned-task": ("motor map", "task"),
                  "sac": ("SAC", None), "sac-drf": ("SAC", "drf"),
                  "ppo": ("PPO", None), "ppo-drf": ("PPO", "drf")}


def curve_steps(total: int, points: int) -> tuple[int, ...]:
    """The training actions after which a learning curve tests a learner: ``points`` equal
    shares of ``total`` (the last is ``total``); none for fewer than two points."""
    if points < 2:
        return ()
    return tuple(sorted({max(1, round(total * i / points)) for i in range(1, points + 1)}))


#: the policies of the heading tables (Tables 4-5), in column order
HEADING_ORDER = ("fixed", "learned") + BOUND_ORDER + BASELINE_ORDER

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


#: ``scipy.stats.t.ppf(0.975, dof)`` for dof 1..60, as scipy computes them (tests/test_evaluation.py
#: checks every entry): the tables of a compare of up to 61 seeds need no scipy.stats, whose
#: import costs ~0.45 s of CPU in every process that tabulates
_T975 = (
    12.706204736174694, 4.302652729749462, 3.1824463052837078, 2.7764451051977934,
    2.5705818356363146, 2.4469118511449786, 2.364624251592784, 2.306004135204166,
    2.262157162798205, 2.228138851986274, 2.200985160091639, 2.1788128296672284,
    2.1603686564627913, 2.144786687917804, 2.131449545559776, 2.1199052992212546,
    2.1098155778333156, 2.1009220402410382, 2.0930240544083087, 2.085963447265864,
    2.0796138447276795, 2.0738730679040254, 2.0686576104190486, 2.0638985616280245,
    2.0595385527532972, 2.0555294386428735, 2.0518305164802846, 2.0484071417952454,
    2.045229642132703, 2.0422724563012378, 2.039513446396408, 2.0369333434601016,
    2.0345152974493383, 2.0322445093177186, 2.030107928250343, 2.0280940009804502,
    2.0261924630291093, 2.0243941639119694, 2.022690920036761, 2.021075390306273,
    2.019540970441376, 2.0180817028184443, 2.016692199227824, 2.0153675744437636,
    2.014103388880846, 2.012895598919429, 2.0117405137297655, 2.010634757624232,
    2.0095752371292392, 2.008559112100761, 2.007583770315836, 2.006646805061688,
    2.0057459953178687, 2.0048792881880564, 2.0040447832891455, 2.003240718847872,
    2.002465459291007, 2.0017174841452356, 2.000995378088267, 2.0002978220142604,
)


def t_quantile_975(dof: int) -> float:
    """Two-sided 95 % Student-t quantile for ``dof`` degrees of freedom."""
    if 1 <= dof <= len(_T975):
        return _T975[dof - 1]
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


@dataclass(frozen=True)
class GainShare:
    """The learned policy's share of the gain a bound achieves over the fixed weights,
    ``(F - L) / (F - C)`` of the means over seeds (1: as good as the bound, 0: as fixed,
    negative: worse than fixed), with a 95 % bootstrap interval over the seeds (None: one
    seed). ``value`` None: the bound is not better than fixed (no gain to share)."""

    value: float | None
    lo: float | None
    hi: float | None
    n: int

    def text(self) -> str:
        if self.value is None:
            return "– (bound not better than fixed)"
        if self.lo is None:
            return f"{self.value:.2f}"
        return f"{self.value:.2f} [{self.lo:.2f}, {self.hi:.2f}]"

    def as_dict(self) -> dict:
        return {"value": self.value, "ci95_low": self.lo, "ci95_high": self.hi, "n": self.n}


def gain_share(fixed, learned, bound, resamples: int = 2000) -> GainShare:
    """:class:`GainShare` of per-seed values (three sequences paired by seed, lower is
    better): the point value from the means, the interval from ``resamples`` resamplings of
    the seeds (a generator seeded 0: the same numbers every time; resamplings where the
    bound is not better than fixed are left out)."""
    f, lo_, b = (np.asarray(list(v), dtype=np.float64) for v in (fixed, learned, bound))
    n = len(f)
    if n == 0 or not len(lo_) == len(b) == n:
        raise ValueError("gain_share needs the same, non-zero number of values for each")
    den = f.mean() - b.mean()
    if den <= 0:
        return GainShare(None, None, None, n)
    value = float((f.mean() - lo_.mean()) / den)
    if n < 2:
        return GainShare(value, None, None, n)
    idx = np.random.default_rng(0).integers(0, n, size=(resamples, n))
    fd = f[idx].mean(axis=1)
    d = fd - b[idx].mean(axis=1)
    ok = d > 0
    r = (fd[ok] - lo_[idx][ok].mean(axis=1)) / d[ok]
    lo, hi = np.percentile(r, [2.5, 97.5]) if len(r) else (None, None)
    return GainShare(value, None if lo is None else float(lo), None if hi is None else float(hi),
                     n)
