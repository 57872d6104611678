"""Assembling a :class:`~cnnav.robot.interface.Reading`, the same way for every robot."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import NamedTuple

from cnnav.config import RobotConfig
from cnnav.robot.interface import Pose, Reading
from cnnav.robot.sonar import pair_ranges
from cnnav.robot.targets import Point, TargetQueue, target_percept


class ActionOutcome(NamedTuple):
    """What a robot's last action did (reset: nothing): collided, a new contact, the targets
    found, the rotation [deg] and path [m] executed, the bumper bits pressed
    (:class:`~cnnav.robot.interface.Reading` has each)."""

    collided: bool = False
    new_contact: bool = False
    found: tuple[int, ...] = ()
    turned_deg: float = 0.0
    moved_m: float = 0.0
    bumpers: int = 0


def assemble_reading(
    *,
    ranges: Sequence[float],
    robot: RobotConfig,
    pose: Pose,
    sensor_pose: Pose,
    targets: TargetQueue,
    last: ActionOutcome,
    time_s: float,
    line_clear: Callable[[Point, Point], bool],
) -> Reading:
    """A reading from the ring's ``ranges`` [m] and the robot's state.

    ``pose`` is the reported (true, if known) pose, from which the reward's true target bearing
    is taken; ``sensor_pose`` the pose the target sensor works from (the same in the simulator,
    odometry on a real robot). ``last``: what the last action did; ``line_clear(a, b)`` tells
    whether no wall cuts the segment (used only with an occluding target sensor).
    """
    d_left, d_front, d_right = pair_ranges(ranges, robot.sonar)
    bearing = phase = distance = None
    detected = False
    if targets.xy is not None:
        bearing = pose.bearing_to(*targets.xy)
        phase, distance, detected = target_percept(sensor_pose, targets.xy, robot.target)
        if detected and robot.target.occluded:
            detected = line_clear((sensor_pose.x, sensor_pose.y), targets.xy)
    collided, new_contact, found, turned, moved, bumpers = last
    return Reading(
        d_front=d_front,
        d_left=d_left,
        d_right=d_right,
        sonar=tuple(map(float, ranges)),
        target_detected=detected,
        target_phase_deg=phase if detected else None,
        target_distance_m=distance if detected else None,
        pose=pose,
        target_bearing_deg=bearing,
        target_xy=targets.xy,
        active_target=targets.active,
        collided=collided,
        new_contact=new_contact,
        targets_found=found,
        done=targets.done,
        turned_deg=turned,
        moved_m=moved,
        time_s=time_s,
        bumpers=bumpers,
    )
