"""Selection network and motor-map learning (SPEC §5, paper §2.3.3-2.3.4, Eqs. 4-5).

The pattern vector holds one entry per pattern code, created at its first occurrence with
weights k = (k_o, k_a, k_p) uniform on the simplex, exploration sigma = sigma0, DRF baseline
b = 0, a use count and the first and last step it occurred (the occurrence lag).

Learning, with pattern q at step t: noise g ~ N(0, sigma_q^2) (3 values) is added to k_q for
the action (Eq. 4); after observing DRF(t):
``k <- clip(k + eps g, 0, 1)`` if DRF > b_q (Eq. 5; or projected onto the simplex, config
``learning.weights``), then ``sigma_q <- lam sigma_q`` and
``b_q <- b_q + beta (DRF - b_q)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnnav.config import LearningConfig
from cnnav.modelfile import PatternEntry


def simplex_weights(rng: np.random.Generator) -> np.ndarray:
    """Three weights uniform on the simplex (k >= 0, sum 1) [dimensionless]."""
    return rng.dirichlet((1.0, 1.0, 1.0))


def exploration_noise(sigma: float, rng: np.random.Generator) -> np.ndarray:
    """g ~ N(0, sigma^2), three values [weight]."""
    return rng.normal(0.0, sigma, size=3)


def project_simplex(v: np.ndarray, total: float = 1.0) -> np.ndarray:
    """The point of {k >= 0, sum k = total} nearest to ``v`` (Euclidean; the sort-based
    algorithm of Held et al. 1974 / Duchi et al. 2008) [weight]."""
    u = np.sort(v)[::-1]
    css = np.cumsum(u) - total
    idx = np.arange(1, len(v) + 1)
    rho = int(np.nonzero(u - css / idx > 0)[0][-1])
    return np.maximum(v - css[rho] / (rho + 1), 0.0)


def efferent_update(k: np.ndarray, g: np.ndarray, drf: float, b: float,
                    cfg: LearningConfig) -> tuple[np.ndarray, bool]:
    """Eq. 5: ``k + eps g`` if DRF > b, else k unchanged; then bounded as ``cfg.weights``
    says: clipped to [0, 1], or projected onto the simplex of sum ``cfg.weight_sum``.
    Returns (k, moved)."""
    if drf > b:
        k = k + cfg.eps * g
        if cfg.weights == "simplex":
            return project_simplex(k, cfg.weight_sum), True
        return np.clip(k, 0.0, 1.0), True
    return k, False


def phase_update(phase: float, g_phase: float, drf: float, b: float, limit_deg: float) -> float:
    """Eq. 5 for the action phase: ``phase + eps g_phase`` if DRF > b, clipped to
    ``±limit_deg`` [deg]; ``g_phase`` the phase's exploration noise [deg]. (``eps`` is
    applied by the caller's config: this takes ``eps g_phase``.)"""
    if drf > b:
        return min(max(phase + g_phase, -limit_deg), limit_deg)
    return phase


def decay_sigma(sigma: float, cfg: LearningConfig) -> float:
    """sigma <- lam sigma, at every use of the pattern [weight]."""
    return sigma * cfg.lam


def update_baseline(b: float, drf: float, cfg: LearningConfig) -> float:
    """b <- b + beta (DRF - b): running average of the RF increase under the pattern."""
    return b + cfg.beta * (drf - b)


@dataclass
class PatternState:
    """Mutable state of one pattern-vector entry."""

    code: int
    k: np.ndarray
    sigma: float
    b: float = 0.0
    count: int = 0
    first_step: int = 0
    last_step: int = 0
    #: the action phase phi_q added to A_F [deg] (learning.phase_deg; 0 without)
    phase: float = 0.0

    def entry(self) -> PatternEntry:
        return PatternEntry(code=self.code, k=tuple(float(v) for v in self.k),
                            sigma=float(self.sigma), b=float(self.b), count=self.count,
                            first_step=self.first_step, last_step=self.last_step,
                            phase=float(self.phase))

    @classmethod
    def from_entry(cls, e: PatternEntry) -> PatternState:
        return cls(code=e.code, k=np.array(e.k, dtype=np.float64), sigma=e.sigma, b=e.b,
                   count=e.count, first_step=e.first_step, last_step=e.last_step,
                   phase=e.phase)


class PatternVector:
    """The pattern vector: code -> :class:`PatternState`, in order of first occurrence."""

    def __init__(self, entries: list[PatternState] | None = None):
        self._by_code: dict[int, PatternState] = {e.code: e for e in entries or ()}

    def __len__(self) -> int:
        return len(self._by_code)

    def __contains__(self, code: int) -> bool:
        return code in self._by_code

    def __iter__(self):
        return iter(self._by_code.values())

    def codes(self) -> set[int]:
        return set(self._by_code)

    def get(self, code: int) -> PatternState | None:
        return self._by_code.get(code)

    def get_or_create(self, code: int, step: int, sigma0: float,
                      rng: np.random.Generator, phase_deg: float = 0.0
                      ) -> tuple[PatternState, bool]:
        """The entry of ``code``, created at its first occurrence: random simplex k and, with
        ``phase_deg`` > 0, a phase ~ U(-phase_deg, phase_deg) [deg] (drawn after k; nothing
        drawn without it, so the generator's stream is the same as before phases existed)."""
        e = self._by_code.get(code)
        if e is not None:
            return e, False
        k = simplex_weights(rng)
        phase = float(rng.uniform(-phase_deg, phase_deg)) if phase_deg > 0 else 0.0
        e = PatternState(code=code, k=k, sigma=sigma0, first_step=step, last_step=step,
                         phase=phase)
        self._by_code[code] = e
        return e, True

    def entries(self) -> tuple[PatternEntry, ...]:
        return tuple(e.entry() for e in self._by_code.values())

    @classmethod
    def from_entries(cls, entries) -> PatternVector:
        return cls([PatternState.from_entry(e) for e in entries])
