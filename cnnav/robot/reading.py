"""Assembling a :class:`~cnnav.robot.interface.Reading`, the same way for every robot."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from cnnav.config import RobotConfig
from cnnav.robot.interface import Pose, Reading
from cnnav.robot.sonar import pair_ranges
from cnnav.robot.targets import Point, TargetQueue, target_percept


def assemble_reading(
    *,
    ranges: Sequence[float],
    robot: RobotConfig,
    pose: Pose,
    sensor_pose: Pose,
    targets: TargetQueue,
    last: tuple[bool, bool, tuple[int, ...], float, float],
    time_s: float,
    line_clear: Callable[[Point, Point], bool],
) -> Reading:
    """A reading from the ring's ``ranges`` [m] and the robot's state.

    ``pose`` is the reported (true, if known) pose, from which the reward's true target bearing
    is taken; ``sensor_pose`` the pose the target sensor works from (the same in the simulator,
    odometry on a real robot). ``last`` = (collided, new contact, targets found, turned [deg],
    moved [m]) of the last action; ``line_clear(a, b)`` tells whether no wall cuts the segment (used only
    with an occluding target sensor).
    """
    d_left, d_front, d_right = pair_ranges(ranges, robot.sonar)
    bearing = phase = distance = None
    detected = False
    if targets.xy is not None:
        bearing = pose.bearing_to(*targets.xy)
        phase, distance, detected = target_percept(sensor_pose, targets.xy, robot.target)
        if detected and robot.target.occluded:
            detected = line_clear((sensor_pose.x, sensor_pose.y), targets.xy)
    collided, new_contact, found, turned, moved = last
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
    )
