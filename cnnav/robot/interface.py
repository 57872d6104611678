"""The one robot interface shared by the simulator and the real P3-AT link.

A robot is driven one whole action at a time (SPEC §1): the loop calls :meth:`Robot.sense`,
decides an :class:`Action`, calls :meth:`Robot.act` (rotate on the spot, then drive forward)
and senses again. Every implementation must pass :func:`cnnav.robot.conformance.check_robot`.

Frames and units: the arena frame has x to the right, y up, lengths in metres; headings and
bearings are degrees, counter-clockwise positive (to the left), wrapped to (-180, 180].
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from cnnav.quantities import quantity, unlogged


def wrap_deg(angle_deg: float) -> float:
    """``angle_deg`` wrapped to (-180, 180] [deg]."""
    a = math.fmod(angle_deg, 360.0)
    if a <= -180.0:
        a += 360.0
    elif a > 180.0:
        a -= 360.0
    return a


@dataclass(frozen=True, slots=True)
class Pose:
    """A planar pose: position ``x, y`` [m] and heading ``theta_deg`` [deg, CCW from +x]."""

    x: float = quantity("robot position x", "m")
    y: float = quantity("robot position y", "m")
    theta_deg: float = quantity("robot heading, CCW from +x", "deg")

    def bearing_to(self, x: float, y: float) -> float:
        """Bearing of the point ``(x, y)`` relative to the heading, in (-180, 180] [deg]."""
        return wrap_deg(math.degrees(math.atan2(y - self.y, x - self.x)) - self.theta_deg)

    def distance_to(self, x: float, y: float) -> float:
        """Distance from the pose's position to ``(x, y)`` [m]."""
        return math.hypot(x - self.x, y - self.y)


@dataclass(frozen=True, slots=True)
class Reading:
    """Everything a robot reports after an action (or a reset).

    Sensors (what the controller may use):
      - ``d_front, d_left, d_right`` [m]: minimum range of the front / left / right sonar pair
        (config ``robot.sonar.front`` / ``left`` / ``right``), each in [min_m, max_m].
      - ``sonar`` [m]: the range of every sonar of the ring, in ring order (eight on a P3-AT).
      - ``target_detected``: the target sensor hears the active target (range and cone).
      - ``target_phase_deg`` [deg]: its bearing, positive = target to the LEFT; None if not
        detected.
      - ``target_distance_m`` [m]: its distance; None if not detected.

    Ground truth (for the reward, the statistics and the plots):
      - ``pose``: the true pose.
      - ``target_bearing_deg`` [deg]: true bearing of the active target, detected or not,
        in (-180, 180]; None when no target is active.
      - ``target_xy`` [m]: true position of the active target; None when no target is active.
      - ``active_target``: number of the active target; None when the sequence is done.

    Outcome of the last action (reset: no collision, nothing found):
      - ``collided``: the body touched a wall or an obstacle during the action (an *action in
        contact*; a robot pressed against a wall for five actions gives five).
      - ``new_contact``: a contact began during the action: the body was out of contact at
        some moment of it (or at its start) and then touched (a *contact event*, the paper's
        collision, docs/collisions.md; pressed for five actions: one, on the first).
        The simulator takes it from its physics steps; the P3-AT from its bumpers (the rising
        edge of ``collided``).
      - ``bumpers``: the bumper segments pressed at some moment of the action (or, after a
        reset, at rest there), as the SIP's stall/bumper word lays them out: bit 1 + i rear
        segment i, bit 9 + i front segment i, i = 0..4 from the robot's left to its right
        (:mod:`cnnav.robot.bumpers`); 0 when none. The simulator takes them from its contacts,
        the P3-AT from its SIPs.
      - ``targets_found``: numbers of the targets found during the action, in order.
      - ``done``: every target of the sequence has been found.
      - ``turned_deg`` [deg], ``moved_m`` [m]: rotation and forward move actually executed
        (the simulator: the forward path's length; the P3-AT: the net odometric displacement
        along the heading), a back-off counting negative.
      - ``time_s`` [s]: simulated (or wall-clock) time since the reset.
    """

    d_front: float = quantity("front sonar pair range", "m")
    d_left: float = quantity("left sonar pair range", "m")
    d_right: float = quantity("right sonar pair range", "m")
    sonar: tuple[float, ...] = unlogged("range of every sonar of the ring [m]")
    target_detected: bool = quantity("the target sensor hears the active target")
    target_phase_deg: float | None = quantity("sensed target bearing, + left; absent if unheard",
                                              "deg")
    target_distance_m: float | None = quantity("sensed target distance; absent if unheard", "m")
    pose: Pose = quantity("the true pose")
    target_bearing_deg: float | None = quantity("true bearing of the active target; or absent",
                                                "deg")
    target_xy: tuple[float, float] | None = unlogged("true position of the active target [m]")
    active_target: int | None = quantity("number of the active target; absent when done")
    collided: bool = quantity("the body touched a wall or obstacle during the action",
                              key="collision")
    new_contact: bool = quantity("a contact began during the action (a contact event, the "
                                 "paper's collision)", key="contact_event")
    targets_found: tuple[int, ...] = quantity("numbers of the targets found during the action")
    done: bool = quantity("every target of the sequence has been found")
    turned_deg: float = quantity("rotation actually executed", "deg", default=0.0)
    moved_m: float = quantity("forward move actually driven (a back-off negative)", "m",
                              default=0.0)
    time_s: float = quantity("time since the reset (simulated or wall clock)", "s", default=0.0)
    bumpers: int = quantity("bumper segments pressed during the action (SIP layout: bits 1-5 "
                            "rear, 9-13 front, from the left)", default=0)


@dataclass(frozen=True, slots=True)
class Action:
    """One whole action: back off ``reverse_m`` [m, >= 0] straight backwards (the bumper
    reflex's; 0 otherwise), rotate on the spot by ``rotation_deg`` [deg, CCW positive], then
    drive ``forward_m`` [m, >= 0] along the new heading (less if blocked)."""

    rotation_deg: float = quantity("final rotation A_F commanded", "deg", key="a_f")
    forward_m: float = quantity("forward move commanded", "m")
    reverse_m: float = quantity("backward move commanded before the rotation (bumper reflex)",
                                "m", default=0.0)


def check_action(action: Action) -> None:
    """Refuse an action a robot cannot drive: its values must be finite, its moves >= 0."""
    r, f, b = action.rotation_deg, action.forward_m, action.reverse_m
    if not all(map(math.isfinite, (r, f, b))) or f < 0 or b < 0:
        raise ValueError(f"act({r}, {f}, reverse {b}): need finite values, forward and "
                         "reverse >= 0")


class RobotClosedError(RuntimeError):
    """A closed robot (or one never reset) was asked to sense or act."""


class Robot(ABC):
    """A robot driven one action at a time; a context manager that closes on exit.

    Methods:
      - ``reset(rng=, pose=, targets=) -> Reading``: start an episode at ``pose`` (default: the
        arena's start pose) with the target sequence ``targets`` (default: the arena's); the
        sequence is consumed lazily, so it may be a finite list (tests) or an infinite
        generator (learning). ``rng`` is the run's one generator (sensor noise, moving target).
      - ``sense() -> Reading``: read the sensors; does not move the robot.
      - ``act(action)``: one whole :class:`Action`: back off ``action.reverse_m`` [m], rotate
        on the spot by ``action.rotation_deg`` [deg, CCW positive], then drive
        ``action.forward_m`` [m] along the new heading (less if blocked).
      - ``close()``: release the robot; idempotent. ``closed`` tells whether it was called.

    ``defer_interrupts``: whether the phase loop may let a first Ctrl-C wait for the end of the
    current action (True for the simulator); a real robot says False, so Ctrl-C stops it at
    once.
    """

    defer_interrupts: bool = True

    @abstractmethod
    def reset(
        self,
        *,
        rng: np.random.Generator,
        pose: Pose | None = None,
        targets: Iterable[int] | None = None,
    ) -> Reading: ...

    @abstractmethod
    def sense(self) -> Reading: ...

    @abstractmethod
    def act(self, action: Action) -> None: ...

    @abstractmethod
    def close(self) -> None: ...

    @property
    @abstractmethod
    def closed(self) -> bool: ...

    def __enter__(self) -> Robot:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()
