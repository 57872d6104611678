"""Stimuli scaling (SPEC §2): a robot reading and the previous rotation -> six stimuli in [-1, 1].

Order F, L, R, T, O, P (front, left, right obstacle distance; target distance; previous
rotation; target phase), the order of :data:`cnnav.model.rdcnn.STIMULUS_CELLS`.
"""

from __future__ import annotations

from cnnav.config import ExperimentConfig


def scale_distance(d_m: float, d_min: float = 0.15, d_max: float = 5.0) -> float:
    """Sonar distance [m] -> [-1, 1]: ``2 D / d_max - 1`` with D clipped to [d_min, d_max]
    (so -1 is about contact and +1 nothing within range)."""
    d = min(max(d_m, d_min), d_max)
    return 2.0 * d / d_max - 1.0


def scale_target_distance(dist_m: float | None, range_m: float = 3.0) -> float:
    """Target distance [m] -> [-1, 1]: ``2 min(dist, range)/range - 1``; +1 if not detected."""
    if dist_m is None:
        return 1.0
    return 2.0 * min(dist_m, range_m) / range_m - 1.0


def scale_phase(phase_deg: float | None, cone_deg: float = 90.0) -> float:
    """Target phase [deg] -> [-1, 1]: ``p / cone`` clipped; 0 if not detected."""
    if phase_deg is None:
        return 0.0
    return min(max(phase_deg / cone_deg, -1.0), 1.0)


def scale_rotation(prev_rotation_deg: float, max_turn_deg: float = 90.0) -> float:
    """Previous rotation A_F(t-1) [deg] -> [-1, 1]: ``clip(A_F / max_turn, -1, 1)``."""
    return min(max(prev_rotation_deg / max_turn_deg, -1.0), 1.0)


def stimuli(reading, prev_rotation_deg: float, config: ExperimentConfig) -> tuple[float, ...]:
    """The six scaled stimuli (F, L, R, T, O, P) of a reading."""
    s = config.robot.sonar
    t = config.robot.target
    return (
        scale_distance(reading.d_front, s.min_m, s.max_m),
        scale_distance(reading.d_left, s.min_m, s.max_m),
        scale_distance(reading.d_right, s.min_m, s.max_m),
        scale_target_distance(reading.target_distance_m if reading.target_detected else None,
                              t.range_m),
        scale_rotation(prev_rotation_deg, config.behaviours.max_turn_deg),
        scale_phase(reading.target_phase_deg if reading.target_detected else None, t.cone_deg),
    )
