"""Sensing neurons (SPEC §3, paper §2.3.1 and §2.3.4).

One SN per stimulus (F, L, R, T, O, P). Its input u in [-1, 1] falls in one of ``bins`` equal
bins, ``i(u) = min(floor((u + 1) / (2 / bins)), bins - 1)``, and its output, the initial
condition of its RD-CNN cell, is ``SN(u) = u + theta_i(u)`` with step amplitudes theta in
[theta_min, theta_max] (all zero at the start: an untrained SN is the identity).
"""

from __future__ import annotations

import math

import numpy as np

from cnnav.config import SensingConfig

N_STIMULI = 6

#: ``sensing.inputs`` -> the SNs (stimulus indices, F L R T O P order) whose outputs reach
#: the RD-CNN: all six, or only L and R (paper §2.3.2: C(1,4) and C(4,1), Fig. 3(b))
FED_SNS = {"six": (0, 1, 2, 3, 4, 5), "two_obstacle": (1, 2)}


#: inputs within this of a bin edge count as on it (so -0.8 falls in bin 1 although
#: -0.8 + 1 is 0.19999999999999996 in floating point)
_EDGE = 1e-9


def sn_bin(u, bins: int = 10):
    """Bin index of input(s) u in [-1, 1] (inputs outside are clipped first) [index]."""
    u = np.clip(np.asarray(u, dtype=np.float64), -1.0, 1.0)
    return np.minimum(np.floor((u + 1.0) * (bins / 2.0) + _EDGE).astype(np.int64), bins - 1)


def sn_output(u, theta: np.ndarray):
    """SN(u) = u + theta[i(u)] for one SN with step amplitudes ``theta`` (shape (bins,))."""
    theta = np.asarray(theta, dtype=np.float64)
    return np.asarray(u, dtype=np.float64) + theta[sn_bin(u, theta.shape[-1])]


def _bin(u: float, bins: int) -> int:
    """:func:`sn_bin` of one float, without arrays (the same index)."""
    return min(math.floor((min(max(u, -1.0), 1.0) + 1.0) * (bins / 2.0) + _EDGE), bins - 1)


def sn_outputs(stimuli, theta: np.ndarray) -> list[float]:
    """All six SN outputs of one set of stimuli, in plain floats (once per action):
    ``stimuli`` six values in [-1, 1], ``theta`` (6, bins) -> six outputs [state];
    ``sn_output(stimuli[k], theta[k])`` for each, bit for bit."""
    bins = theta.shape[-1]
    scale, last, item = bins / 2.0, bins - 1, theta.item
    return [u + item(k, min(math.floor((min(max(u, -1.0), 1.0) + 1.0) * scale + _EDGE), last))
            for k, u in enumerate(stimuli)]


def lattice_inputs(sn: list[float], fed: tuple[int, ...]) -> list[float]:
    """The initial conditions of the six stimulus cells [state]: the SN outputs ``sn`` of
    the SNs in ``fed``, 0 for the others (their cells start at rest, as in paper §2.3.2)."""
    return [v if k in fed else 0.0 for k, v in enumerate(sn)]


def initial_theta(cfg: SensingConfig) -> np.ndarray:
    """Untrained step amplitudes: zeros of shape (6, bins)."""
    return np.zeros((N_STIMULI, cfg.bins))


def afferent_update(
    theta: np.ndarray, sn: int, u: float, m: float, cfg: SensingConfig, rng: np.random.Generator
) -> np.ndarray:
    """Afferent learning step (§2.3.4): perturb the step of SN ``sn`` at input ``u``.

    ``theta_i += rnd``, rnd ~ U(-m, m), kept only if the result stays in
    [theta_min, theta_max] (and, with ``cfg.monotone``, between its neighbours' steps, so
    that SN(u) = u + theta_i(u) stays increasing). Returns a new array; ``theta`` is not
    modified.
    One uniform number is always drawn, so the generator's stream does not depend on the
    outcome.
    """
    out = np.array(theta, dtype=np.float64, copy=True)
    i = _bin(u, out.shape[-1])
    new = out[sn, i] + rng.uniform(-m, m)
    lo, hi = cfg.theta_min, cfg.theta_max
    if cfg.monotone:
        row = out[sn]
        lo = max(lo, row[i - 1]) if i > 0 else lo
        hi = min(hi, row[i + 1]) if i + 1 < len(row) else hi
    if lo <= new <= hi:
        out[sn, i] = new
    return out
