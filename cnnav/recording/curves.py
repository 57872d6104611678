"""Learning curves: a recorder that keeps a few scalars per action (for Figs. 4 and 7)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnnav.records import StepRecord


@dataclass(frozen=True)
class Curves:
    """Per-action arrays of a phase (length = actions). ``collided``: the action was in
    contact; ``new_contact``: a contact began during it (a contact event)."""

    step: np.ndarray
    code: np.ndarray
    new_pattern: np.ndarray
    k: np.ndarray  # (n, 3) weights used
    rf: np.ndarray
    collided: np.ndarray
    new_contact: np.ndarray
    found: np.ndarray  # targets found during the action
    sigma: np.ndarray

    def windows(self, width: int) -> dict[str, np.ndarray]:
        """Sums / means over consecutive windows of ``width`` actions (last one may be short);
        ``collisions``: contact events, ``contact_actions``: actions in contact."""
        n = len(self.step)
        edges = np.arange(0, n, width)
        out = {"start": self.step[edges] if n else np.array([], dtype=np.int64)}

        def red(a, fn):
            return np.array([fn(a[i : i + width]) for i in edges])

        out["new_patterns"] = red(self.new_pattern.astype(int), np.sum)
        out["collisions"] = red(self.new_contact.astype(int), np.sum)
        out["contact_actions"] = red(self.collided.astype(int), np.sum)
        out["targets"] = red(self.found, np.sum)
        out["mean_rf"] = red(self.rf, np.mean)
        out["mean_sigma"] = red(self.sigma, np.mean)
        out["actions"] = red(self.found, len)
        return out

    def most_used(self, n: int = 4) -> list[int]:
        codes, counts = np.unique(self.code, return_counts=True)
        order = np.lexsort((codes, -counts))
        return [int(codes[i]) for i in order[:n]]


class CurveRecorder:
    """Keeps step, code, new-pattern flag, k, RF, contact, targets found, sigma and contact
    event."""

    def __init__(self):
        self._rows: list[tuple] = []

    def record(self, rec: StepRecord) -> None:
        d = rec.decision
        self._rows.append((rec.step, d.code, d.new_pattern, *d.k, rec.outcome.reward.rf,
                           rec.after.collided, len(rec.after.targets_found), d.sigma,
                           rec.after.new_contact))

    def close(self) -> None:
        pass

    def curves(self) -> Curves:
        a = np.array(self._rows, dtype=np.float64).reshape(-1, 11)
        return Curves(
            step=a[:, 0].astype(np.int64), code=a[:, 1].astype(np.int64),
            new_pattern=a[:, 2].astype(bool), k=a[:, 3:6], rf=a[:, 6],
            collided=a[:, 7].astype(bool), new_contact=a[:, 10].astype(bool),
            found=a[:, 8].astype(np.int64), sigma=a[:, 9],
        )
