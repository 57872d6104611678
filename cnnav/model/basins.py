"""Basins of attraction of the RD-CNN patterns (paper Fig. 3).

Vary the initial conditions of C(1,4) (top-right corner, the L sensor's cell) and C(4,1)
(bottom-left, the R sensor's cell) over an N x N grid in [-1, 1], all other x1 = 0 and
x2 ~ U(-x2_init, x2_init) from the seeded generator; settle each lattice and record its code.
With learned sensing neurons the two grid values first pass through SN_L and SN_R (Fig. 3(b)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnnav.config import RDCNNConfig
from cnnav.model.rdcnn import N_SIDE, Settler, code_to_pattern
from cnnav.model.sensing import sn_output

#: cells varied by the basins map, (row, column) 0-based: C(1,4) on x, C(4,1) on y
X_CELL = (0, 3)
Y_CELL = (3, 0)
#: the sensing neurons that feed them (stimulus index of L and R)
X_SN, Y_SN = 1, 2


@dataclass(frozen=True)
class BasinsMap:
    """A basins map.

    values : (N,) grid values of both inputs in [-1, 1] [scaled stimulus]
    codes  : (N, N) uint16, ``codes[iy, ix]`` is the pattern for C(4,1) <- values[iy] and
             C(1,4) <- values[ix]
    settled : (N, N) bool
    learned : whether the inputs passed through learned sensing neurons
    """

    values: np.ndarray
    codes: np.ndarray
    settled: np.ndarray
    learned: bool

    def patterns(self) -> list[tuple[int, int]]:
        """Distinct codes with their areas in grid cells, largest area first (ties by code)."""
        codes, counts = np.unique(self.codes, return_counts=True)
        order = np.lexsort((codes, -counts))
        return [(int(codes[i]), int(counts[i])) for i in order]

    def summary(self, seed: int) -> dict:
        n = self.codes.shape[0]
        pats = self.patterns()
        return {
            "grid": n,
            "seed": seed,
            "learned_sensing_neurons": self.learned,
            "x_cell": "C(1,4)",
            "y_cell": "C(4,1)",
            "distinct_patterns": len(pats),
            "unsettled_cells": int((~self.settled).sum()),
            "patterns": [
                {
                    "code": code,
                    "cells": count,
                    "area_fraction": count / (n * n),
                    "rows": ["".join("#" if v > 0 else "." for v in row)
                             for row in code_to_pattern(code)],
                }
                for code, count in pats
            ],
        }


def basins_map(
    n: int,
    rng: np.random.Generator,
    params: RDCNNConfig | None = None,
    theta: np.ndarray | None = None,
    settler: Settler | None = None,
    progress=None,
) -> BasinsMap:
    """Compute the N x N basins map (see module doc). ``theta`` (6, bins) are learned SN steps.

    ``progress(done, total)`` is called after each chunk of lattices (results do not depend on
    the chunking: every x2 is drawn up front).
    """
    if n < 2:
        raise ValueError("the grid needs at least 2 points per axis")
    values = np.linspace(-1.0, 1.0, n)
    xin, yin = values, values
    if theta is not None:
        xin = sn_output(values, theta[X_SN])
        yin = sn_output(values, theta[Y_SN])
    x1 = np.zeros((n, n, N_SIDE, N_SIDE))
    x1[:, :, X_CELL[0], X_CELL[1]] = xin[None, :]
    x1[:, :, Y_CELL[0], Y_CELL[1]] = yin[:, None]
    p = params or RDCNNConfig()
    x2 = rng.uniform(-p.x2_init, p.x2_init, size=(n * n, N_SIDE, N_SIDE))
    x1 = x1.reshape(n * n, N_SIDE, N_SIDE)
    settle = settler or Settler(p)
    codes = np.empty(n * n, dtype=np.uint16)
    settled = np.empty(n * n, dtype=bool)
    chunk = 20_000
    for start in range(0, n * n, chunk):
        res = settle(x1[start : start + chunk], x2[start : start + chunk])
        codes[start : start + chunk] = res.codes
        settled[start : start + chunk] = res.settled
        if progress is not None:
            progress(min(start + chunk, n * n), n * n)
    return BasinsMap(
        values=values,
        codes=codes.reshape(n, n),
        settled=settled.reshape(n, n),
        learned=theta is not None,
    )
