"""Basic behaviours (SPEC §6, paper §2.2): three reflexes, each proposing a rotation [deg].

- optomotor ``o``: compensate the previous rotation, ``A_o = -A_F(t-1)``;
- obstacle avoidance ``a``: a simplified virtual-force field on the three pair distances;
- phonotaxis ``p``: turn towards the target phase when the target is heard.

The registry :data:`BEHAVIOURS` maps each name to its behaviour, in the order of the weights
(k_o, k_a, k_p); :func:`behaviour_rotations` runs them all.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from cnnav.config import BehaviourConfig, SonarConfig
from cnnav.robot.interface import Reading


def optomotor(prev_rotation_deg: float) -> float:
    """A_o(t) = -A_F(t-1) [deg]."""
    return -prev_rotation_deg


def avoidance(d_front: float, d_left: float, d_right: float, cfg: BehaviourConfig,
              sonar: SonarConfig) -> float:
    """A_a [deg] from a virtual-force field on the pair distances [m].

    With D clipped to [min_m, max_m], ``w = gain (1/D^2 - 1/max_m^2)`` [dimensionless] per
    pair at bearings 0 (F), +side (L), -side (R):
    ``Rx = 1 - w_F - (w_L + w_R) cos(side)``, ``Ry = (w_R - w_L) sin(side) + sgn w_F`` with
    sgn = +1 if D_L >= D_R else -1 (turn to the freer side); ``A_a = clip(atan2(Ry, Rx), +-90)``.
    """
    def w(d):
        d = min(max(d, sonar.min_m), sonar.max_m)
        return cfg.avoid_gain * (1.0 / (d * d) - 1.0 / (sonar.max_m * sonar.max_m))

    wf, wl, wr = w(d_front), w(d_left), w(d_right)
    side = math.radians(cfg.side_bearing_deg)
    sgn = 1.0 if d_left >= d_right else -1.0
    rx = 1.0 - wf - (wl + wr) * math.cos(side)
    ry = (wr - wl) * math.sin(side) + sgn * wf
    return min(max(math.degrees(math.atan2(ry, rx)), -90.0), 90.0)


def phonotaxis(phase_deg: float | None) -> float:
    """A_p = clip(p, -90, 90) [deg] when the target is detected, else 0."""
    if phase_deg is None:
        return 0.0
    return min(max(phase_deg, -90.0), 90.0)


#: a behaviour: (reading, A_F(t-1) [deg], behaviour config, sonar config) -> its rotation [deg]
Behaviour = Callable[[Reading, float, BehaviourConfig, SonarConfig], float]

#: name -> behaviour, in weight order (k_o, k_a, k_p); the names also name the weights
BEHAVIOURS: dict[str, Behaviour] = {
    "o": lambda reading, prev_rotation_deg, cfg, sonar: optomotor(prev_rotation_deg),
    "a": lambda reading, prev_rotation_deg, cfg, sonar: avoidance(
        reading.d_front, reading.d_left, reading.d_right, cfg, sonar),
    "p": lambda reading, prev_rotation_deg, cfg, sonar: phonotaxis(
        reading.target_phase_deg if reading.target_detected else None),
}


def behaviour_rotations(reading: Reading, prev_rotation_deg: float, cfg: BehaviourConfig,
                        sonar: SonarConfig) -> tuple[float, float, float]:
    """(A_o, A_a, A_p) [deg] for a reading: every behaviour of :data:`BEHAVIOURS`, in order."""
    a_o, a_a, a_p = (b(reading, prev_rotation_deg, cfg, sonar) for b in BEHAVIOURS.values())
    return a_o, a_a, a_p


def final_action(weights, rotations, max_turn_deg: float) -> float:
    """A_F = sum_i w_i A_i clipped to +-max_turn [deg] (Eq. 4 with w = k + g)."""
    a = sum(wi * ai for wi, ai in zip(weights, rotations, strict=True))
    return min(max(a, -max_turn_deg), max_turn_deg)
