"""Basic behaviours (SPEC §6, paper §2.2): three reflexes, each proposing a rotation [deg].

- optomotor ``o``: compensate the previous rotation, ``A_o = -A_F(t-1)``;
- obstacle avoidance ``a``: a simplified virtual-force field on the three pair distances;
- phonotaxis ``p``: turn towards the target phase when the target is heard;

and obstacle avoidance's bumper reflex (:func:`bumper_escape`), which is not weighted: after
an action that pressed the front bumper it drives the next action itself.

The registry :data:`BEHAVIOURS` maps each name to its behaviour, in the order of the weights
(k_o, k_a, k_p); :func:`behaviour_rotations` runs them all.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from cnnav.config import BehaviourConfig, BumperReflexConfig, SonarConfig
from cnnav.robot.bumpers import front_segments, rear_segments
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


def bumper_escape(bumpers: int, d_left: float, d_right: float, cfg: BumperReflexConfig,
                  segments: int, prev_escape_deg: float | None = None,
                  turned_deg: float = 0.0, moved_frac: float = 0.0
                  ) -> tuple[float, float] | None:
    """The bumper reflex (paper §3: obstacle avoidance reads "both contact sensors (i.e. front
    and rear bumpers) and distance sensors"): after an action that pressed the front bumper
    (``bumpers``: the reading's stall/bumper bits, :mod:`cnnav.robot.bumpers`), the next
    action backs off ``cfg.reverse_m`` [m] (not if the rear bumper was pressed too) and turns
    on the spot ``cfg.turn_deg`` [deg] away from the pressed side, with no forward move (the
    action after it is the modulated one again): right (negative) when only segments
    left of the centre were pressed, left when only segments right of it, else towards the
    freer side of the sonar pairs ``d_left``, ``d_right`` [m] (avoidance's rule). An escape
    right after an escape (``prev_escape_deg``: its rotation [deg]) turns the same way, so a
    corner that presses both sides in turn is left by turning on, not by a back-and-forth;
    unless that escape could not turn (``turned_deg``, the rotation it did [deg], under half
    its own: wedged), then the other way.
    It fires only when the bump stopped the robot: the last action drove less than
    ``cfg.blocked_frac`` of its commanded forward move (``moved_frac``, the share it drove;
    an escape's own, which drives no forward move, counts as stopped).
    Returns (rotation [deg], back-off [m]), or None: no front bump, not stopped by it, or the
    reflex is off."""
    if not cfg.enabled or (cfg.blocked_frac < 1.0 and moved_frac >= cfg.blocked_frac):
        return None
    front = front_segments(bumpers, segments)
    if not front:
        return None
    centre = (segments - 1) / 2
    left, right = any(i < centre for i in front), any(i > centre for i in front)
    if prev_escape_deg is not None:
        sign = 1.0 if prev_escape_deg >= 0 else -1.0
        if abs(turned_deg) < 0.5 * abs(prev_escape_deg):
            sign = -sign
    elif left != right:
        sign = -1.0 if left else 1.0
    else:
        sign = 1.0 if d_left >= d_right else -1.0
    back = 0.0 if rear_segments(bumpers, segments) else cfg.reverse_m
    return sign * cfg.turn_deg, back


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


def final_action(weights, rotations, max_turn_deg: float, offset_deg: float = 0.0) -> float:
    """A_F = sum_i w_i A_i (+ the pattern's action phase ``offset_deg``) clipped to
    +-max_turn [deg] (Eq. 4 with w = k + g)."""
    a = sum(wi * ai for wi, ai in zip(weights, rotations, strict=True))
    if offset_deg:
        a += offset_deg
    return min(max(a, -max_turn_deg), max_turn_deg)
