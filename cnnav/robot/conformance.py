"""The conformance check every :class:`~cnnav.robot.Robot` implementation must pass.

It speaks only the interface (no pymunk, no serial port), so it runs unchanged against the
simulator and against an emulated or real P3-AT. Like Gymnasium's ``env_checker``, it raises
on the first failed check with a message saying what was expected.

The caller provides a factory for a fresh robot, a start pose with at least ``forward_m`` plus
half a metre of free space ahead and room to turn on the spot, and a target sequence whose first
target is within the target sensor's range of that pose (and not within ``forward_m`` of it).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence

import numpy as np

from cnnav.config import SonarConfig
from cnnav.robot.interface import Action, Pose, Reading, Robot, RobotClosedError, wrap_deg


class ConformanceError(AssertionError):
    """A robot implementation broke the interface's contract."""


def _expect(ok: bool, what: str) -> None:
    if not ok:
        raise ConformanceError(what)


def _angle_close(a: float, b: float, tol: float) -> bool:
    return abs(wrap_deg(a - b)) <= tol


def check_reading(reading: Reading, sonar: SonarConfig, where: str = "reading") -> None:
    """Types, ranges and internal consistency of one reading."""
    _expect(
        isinstance(reading, Reading), f"{where}: expected a Reading, got {type(reading).__name__}"
    )
    n = len(sonar.ring)
    _expect(len(reading.sonar) == n, f"{where}: {len(reading.sonar)} sonar ranges, expected {n}")
    for i, r in enumerate(reading.sonar):
        _expect(
            isinstance(r, float) and sonar.min_m <= r <= sonar.max_m,
            f"{where}: sonar[{i}] = {r!r} m is not a float in [{sonar.min_m}, {sonar.max_m}]",
        )
    for name, pair in (("d_left", sonar.left), ("d_front", sonar.front), ("d_right", sonar.right)):
        want = min(reading.sonar[i] for i in pair)
        _expect(
            getattr(reading, name) == want,
            f"{where}: {name} = {getattr(reading, name)} is not min of sonars {pair} = {want}",
        )
    p = reading.pose
    _expect(isinstance(p, Pose), f"{where}: pose is not a Pose")
    _expect(-180.0 < p.theta_deg <= 180.0, f"{where}: theta_deg {p.theta_deg} not in (-180, 180]")
    if reading.target_detected:
        _expect(
            reading.target_phase_deg is not None and reading.target_distance_m is not None,
            f"{where}: target detected but phase or distance is None",
        )
    else:
        _expect(
            reading.target_phase_deg is None and reading.target_distance_m is None,
            f"{where}: target not detected but phase or distance given",
        )
    if reading.active_target is None:
        _expect(reading.target_bearing_deg is None, f"{where}: bearing without an active target")
    else:
        _expect(reading.target_bearing_deg is not None, f"{where}: active target without bearing")
    if reading.target_xy is not None and reading.target_bearing_deg is not None:
        want = p.bearing_to(*reading.target_xy)
        _expect(
            _angle_close(reading.target_bearing_deg, want, 1e-6),
            f"{where}: target_bearing_deg {reading.target_bearing_deg} but the target at "
            f"{reading.target_xy} lies at {want} from the pose (positive = CCW)",
        )
    if reading.target_detected and reading.target_bearing_deg is not None:
        _expect(
            _angle_close(reading.target_phase_deg, reading.target_bearing_deg, 10.0),
            f"{where}: phase {reading.target_phase_deg} far from bearing {reading.target_bearing_deg}",
        )
    _expect(isinstance(reading.targets_found, tuple), f"{where}: targets_found is not a tuple")
    _expect(isinstance(reading.collided, bool), f"{where}: collided is not a bool")
    _expect(isinstance(reading.new_contact, bool), f"{where}: new_contact is not a bool")
    _expect(not reading.new_contact or reading.collided,
            f"{where}: new_contact without collided (a contact began, so the body touched)")
    _expect(isinstance(reading.done, bool), f"{where}: done is not a bool")


def check_robot(
    make_robot: Callable[[], Robot],
    *,
    sonar: SonarConfig,
    pose: Pose,
    targets: Sequence[int],
    forward_m: float = 0.25,
    seed: int = 0,
    angle_tol_deg: float = 3.0,
    distance_tol_m: float = 0.03,
) -> list[str]:
    """Run every check against fresh robots from ``make_robot``; returns the names of the
    checks passed, raises :class:`ConformanceError` on the first failure.

    ``sonar`` is the ring the robot reports (count, range limits, pairs); ``pose`` a start pose
    with free space ahead; ``targets`` a sequence whose first target is in sensor range.
    """
    passed: list[str] = []

    def rng() -> np.random.Generator:
        return np.random.default_rng(seed)

    # -- reset and the shape of a reading, actions, close (closed on every path)
    robot = make_robot()
    try:
        _expect(isinstance(robot, Robot), "make_robot() must return a Robot")
        r0 = robot.reset(rng=rng(), pose=pose, targets=list(targets))
        check_reading(r0, sonar, "reset()")
        _expect(
            r0.pose.distance_to(pose.x, pose.y) <= distance_tol_m
            and _angle_close(r0.pose.theta_deg, pose.theta_deg, angle_tol_deg),
            f"reset(pose={pose}) put the robot at {r0.pose}",
        )
        _expect(
            not r0.collided and not r0.new_contact and r0.targets_found == () and not r0.done,
            "reset() reports an outcome"
        )
        _expect(
            r0.active_target == targets[0], f"active target {r0.active_target}, expected {targets[0]}"
        )
        passed.append("reset gives a valid reading at the requested pose")

        s1 = robot.sense()
        check_reading(s1, sonar, "sense()")
        _expect(
            s1.pose.distance_to(r0.pose.x, r0.pose.y) <= 1e-3,
            f"sense() moved the robot: {r0.pose} -> {s1.pose}",
        )
        passed.append("sense does not move the robot")

        # -- forward in free space, along the heading
        robot.act(Action(0.0, forward_m))
        r1 = robot.sense()
        check_reading(r1, sonar, "after act(Action(0, forward))")
        t = math.radians(r0.pose.theta_deg)
        dx, dy = r1.pose.x - r0.pose.x, r1.pose.y - r0.pose.y
        along = dx * math.cos(t) + dy * math.sin(t)
        across = -dx * math.sin(t) + dy * math.cos(t)
        _expect(
            abs(along - forward_m) <= distance_tol_m and abs(across) <= distance_tol_m,
            f"act(0, {forward_m}) in free space moved {along:.4f} m along and {across:.4f} m across "
            "the heading",
        )
        _expect(not r1.collided and not r1.new_contact,
                "act(0, forward) in free space reported a collision")
        passed.append("forward moves forward_m along the heading")

        # -- rotation: +90 is counter-clockwise, on the spot
        robot.act(Action(90.0, 0.0))
        r2 = robot.sense()
        check_reading(r2, sonar, "after act(+90, 0)")
        _expect(
            _angle_close(r2.pose.theta_deg, r1.pose.theta_deg + 90.0, angle_tol_deg),
            f"act(+90, 0) turned from {r1.pose.theta_deg:.2f} to {r2.pose.theta_deg:.2f} deg "
            "(expected +90, counter-clockwise)",
        )
        _expect(
            r2.pose.distance_to(r1.pose.x, r1.pose.y) <= distance_tol_m,
            "act(+90, 0) moved the robot's centre",
        )
        robot.act(Action(-180.0, 0.0))
        r3 = robot.sense()
        _expect(
            _angle_close(r3.pose.theta_deg, r1.pose.theta_deg - 90.0, angle_tol_deg),
            f"act(-180, 0) turned from {r2.pose.theta_deg:.2f} to {r3.pose.theta_deg:.2f} deg",
        )
        passed.append("rotation +90 turns CCW by 90 deg, on the spot")

        # -- phase sign: target to the left -> positive
        bearing = r3.target_bearing_deg
        _expect(bearing is not None, "no bearing to the active target")
        for offset, sign in ((45.0, -1), (-45.0, +1)):  # turn so the target lies at -45 / +45 deg
            robot.act(Action(wrap_deg(bearing + offset), 0.0))
            rp = robot.sense()
            check_reading(rp, sonar, "phase check")
            _expect(rp.target_detected, f"target at {rp.target_bearing_deg:.1f} deg not detected")
            _expect(
                math.copysign(1, rp.target_phase_deg) == sign,
                f"target at {'left' if sign > 0 else 'right'}: phase {rp.target_phase_deg:.1f} deg, "
                "expected " + ("positive" if sign > 0 else "negative"),
            )
            bearing = rp.target_bearing_deg
        passed.append("target phase is positive to the left")

        # -- close: idempotent, then sensing fails
        robot.close()
        robot.close()
        _expect(robot.closed, "closed is False after close()")
        try:
            robot.sense()
        except RobotClosedError:
            pass
        else:
            raise ConformanceError("sense() after close() did not raise RobotClosedError")
        passed.append("close is idempotent and final")
    finally:  # a failed check must not leave the robot (a serial link, a thread) open
        if callable(getattr(robot, "close", None)):
            robot.close()

    # -- sequences are consumed lazily: an endless one is fine
    with make_robot() as robot:
        rg = robot.reset(rng=rng(), pose=pose, targets=itertools.cycle(targets))
        _expect(
            rg.active_target == targets[0] and not rg.done,
            "reset(targets=<endless generator>) did not activate its first target",
        )
    passed.append("target sequences are consumed lazily")

    # -- an empty sequence is done at once
    with make_robot() as robot:
        re = robot.reset(rng=rng(), pose=pose, targets=[])
        check_reading(re, sonar, "reset(targets=[])")
        _expect(re.done and re.active_target is None, "reset(targets=[]) is not done")
        _expect(not re.target_detected, "a target detected with an empty sequence")
    _expect(robot.closed, "leaving the with-block did not close the robot")
    passed.append("context manager closes; an empty sequence is done")
    return passed
