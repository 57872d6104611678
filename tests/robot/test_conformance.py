"""The robot conformance check passes on the simulator and catches broken robots."""

from __future__ import annotations

import pytest

from cnnav.robot.conformance import ConformanceError, check_robot
from cnnav.robot.interface import Action, Pose, Reading
from cnnav.robot.sim import SimRobot

# in three_rooms: H faces north with free space ahead; target 6 is 1.9 m away (through a wall)
POSE = Pose(2.2, 1.2, 90.0)


def test_simulator_conforms(config, three_rooms):
    passed = check_robot(
        lambda: SimRobot(config, three_rooms), sonar=config.robot.sonar, pose=POSE, targets=[6, 1]
    )
    assert len(passed) == 8


class _Clockwise(SimRobot):
    def act(self, action: Action) -> None:
        super().act(Action(-action.rotation_deg, action.forward_m))


class _MirroredPhase(SimRobot):
    def sense(self) -> Reading:
        r = super().sense()
        if r.target_phase_deg is None:
            return r
        fields = {k: getattr(r, k) for k in r.__dataclass_fields__}
        fields["target_phase_deg"] = -r.target_phase_deg
        fields["target_bearing_deg"] = -r.target_bearing_deg
        return Reading(**fields)


class _Unpaired(SimRobot):
    def sense(self) -> Reading:
        r = super().sense()
        fields = {k: getattr(r, k) for k in r.__dataclass_fields__}
        fields["d_front"] = max(r.sonar[3], r.sonar[4])
        return Reading(**fields)


@pytest.mark.parametrize(
    ("cls", "message"),
    [
        (_Clockwise, "expected \\+90, counter-clockwise"),
        (_MirroredPhase, "target_bearing_deg"),
        (_Unpaired, "d_front"),
    ],
)
def test_broken_robots_fail(config, three_rooms, cls, message):
    with pytest.raises(ConformanceError, match=message):
        check_robot(
            lambda: cls(config, three_rooms), sonar=config.robot.sonar, pose=POSE, targets=[6, 1]
        )


@pytest.mark.parametrize("cls", [_Clockwise, _MirroredPhase])
def test_a_failed_check_closes_the_robot(config, three_rooms, cls):
    made: list[SimRobot] = []

    def make():
        made.append(cls(config, three_rooms))
        return made[-1]

    with pytest.raises(ConformanceError):
        check_robot(make, sonar=config.robot.sonar, pose=POSE, targets=[6, 1])
    assert len(made) == 1 and made[0].closed
