"""A recorder that keeps what the trajectory, pattern-sequence and moving-target figures need."""

from __future__ import annotations

import numpy as np

from cnnav.records import StepRecord
from cnnav.robot.interface import Reading


class TrajectoryRecorder:
    """Poses, collisions (where a contact began: contact events), patterns used (with their
    weights) and the target's positions."""

    def __init__(self, start_reading: Reading):
        p = start_reading.pose
        self.path: list[tuple[float, float]] = [(p.x, p.y)]
        self.target_path: list[tuple[float, float] | None] = [start_reading.target_xy]
        self.collisions: list[tuple[float, float]] = []
        self.found: list[tuple[int, int, float, float]] = []  # (step, id, x, y)
        self.codes: list[int] = []
        self.k: list[tuple[float, float, float]] = []
        self.distance: list[float | None] = [_distance(start_reading)]

    def record(self, rec: StepRecord) -> None:
        self.record_reading(rec.step, rec.after)
        self.codes.append(rec.decision.code)
        self.k.append(rec.decision.k)

    def record_reading(self, step: int, after: Reading) -> None:
        """The pose, target, contact and targets found of the reading after action ``step``
        (what a policy without patterns, e.g. the PPO baseline, records)."""
        p = after.pose
        self.path.append((p.x, p.y))
        self.target_path.append(after.target_xy)
        self.distance.append(_distance(after))
        if after.new_contact:
            self.collisions.append((p.x, p.y))
        for t in after.targets_found:
            self.found.append((step, t, p.x, p.y))

    def close(self) -> None:
        pass

    def path_length_m(self) -> float:
        """Length of the path driven [m]: the sum of the straight legs between the poses."""
        return float(np.sum(np.hypot(*np.diff(np.array(self.path), axis=0).T)))

    def pattern_runs(self) -> list[dict]:
        """Consecutive uses of one pattern: code, first step, length, weights (Fig. 11)."""
        runs: list[dict] = []
        for i, (code, k) in enumerate(zip(self.codes, self.k, strict=True)):
            if runs and runs[-1]["code"] == code:
                runs[-1]["length"] += 1
            else:
                runs.append({"code": code, "start": i, "length": 1, "k": list(k)})
        return runs


def _distance(reading: Reading) -> float | None:
    if reading.target_xy is None:
        return None
    return reading.pose.distance_to(*reading.target_xy)
