"""The pymunk simulator: exact actions in free space, walls that stop the robot, targets,
the target sensor's conventions, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cnnav.config import ExperimentConfig
from cnnav.errors import ConfigError
from cnnav.robot import world
from cnnav.robot.interface import Action, Pose, RobotClosedError
from cnnav.robot.sim import SimRobot, rate_command
from cnnav.robot.targets import random_target_order

pytestmark = pytest.mark.slow  # started first (see tests/conftest.py)


def test_rate_command_accounts_for_the_one_step_lag():
    # moving at 0.5 m/s with 0.03 m left: the coming step covers 0.02 m, then 0.01 m remain
    assert rate_command(0.03, 0.5, 0.5, 0.04) == pytest.approx(0.25)
    assert rate_command(10.0, 0.0, 0.5, 0.04) == 0.5
    assert rate_command(-10.0, 0.0, 2.0, 0.04) == -2.0


def test_rotations_and_moves_are_exact_in_free_space(make_arena, make_sim):
    robot = make_sim(make_arena())
    robot.act(Action(37.0, 0.0))
    r = robot.sense()
    assert r.pose.theta_deg == pytest.approx(37.0, abs=0.05)
    assert (r.pose.x, r.pose.y) == pytest.approx((5.0, 5.0), abs=1e-6)
    assert r.turned_deg == pytest.approx(37.0, abs=0.05) and r.moved_m == 0.0
    robot.act(Action(-200.0, 0.0))  # more than half a turn: the heading wraps to (-180, 180]
    assert robot.sense().pose.theta_deg == pytest.approx(-163.0, abs=0.05)
    robot.act(Action(163.0, 0.25))
    r = robot.sense()
    assert (r.pose.x, r.pose.y) == pytest.approx((5.25, 5.0), abs=1e-3)
    assert r.moved_m == pytest.approx(0.25, abs=1e-3) and not r.collided
    assert r.time_s > 0


def test_a_wall_stops_the_robot_and_counts_collisions(make_arena, make_sim):
    # wall along x = 7 (face at 6.95); the robot's nose is 0.313 m ahead of its centre
    robot = make_sim(make_arena(walls=[{"points": [[7, -4], [7, 14]]}]))
    outcomes = []
    for _ in range(10):
        robot.act(Action(0.0, 0.25))
        r = robot.sense()
        outcomes.append(r.collided)
        assert r.pose.x <= 6.95 - 0.313 + 0.005
    assert outcomes == [False] * 6 + [True] * 4  # 1.637 m of free run, then the wall
    assert r.pose.x == pytest.approx(6.95 - 0.313, abs=0.005)
    assert r.moved_m < 0.05 and r.d_front == 0.15
    robot.act(Action(180.0, 0.25))  # turning away from the wall (still touching) and leaving it
    robot.act(Action(0.0, 0.25))
    assert not robot.sense().collided


def _capsule_gap(body: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance (..., K) from each convex polygon ``body`` (..., N, 2) to each segment
    a[k]-b[k] (0 if they intersect), by plain geometry, independent of pymunk."""

    def point_seg(p, s0, s1):  # p (..., 2), s0/s1 broadcastable
        d = s1 - s0
        t = np.clip(((p - s0) * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-300), 0, 1)
        return np.linalg.norm(p - (s0 + t[..., None] * d), axis=-1)

    e0, e1 = body, np.roll(body, -1, axis=-2)  # polygon edges (..., N, 2)
    A, B = a[:, None], b[:, None]  # (K, 1, 2)
    E0, E1 = e0[..., None, :, :], e1[..., None, :, :]  # (..., 1, N, 2)
    gaps = np.minimum(
        point_seg(body[..., :, None, :], a, b).min(-2),  # vertices to segments
        np.minimum(point_seg(A, E0, E1), point_seg(B, E0, E1)).min(-1),  # ends to edges
    )

    def cross(o, p, q):
        return (p[..., 0] - o[..., 0]) * (q[..., 1] - o[..., 1]) - (p[..., 1] - o[..., 1]) * (
            q[..., 0] - o[..., 0]
        )

    crossing = ((cross(A, B, E0) * cross(A, B, E1)) < 0) & (
        (cross(E0, E1, A) * cross(E0, E1, B)) < 0
    )
    inside = (cross(E0, E1, A) >= 0).all(-1) | (cross(E0, E1, B) >= 0).all(-1)  # CCW body
    return np.where(crossing.any(-1) | inside, 0.0, gaps)


def test_random_actions_never_end_inside_a_wall(config, three_rooms):
    """10,000 random actions in three_rooms: after each, the body overlaps no wall or obstacle
    by more than the settle tolerance (pymunk's own contacts) and keeps its distance from every
    wall segment (plain geometry, on every pose at once), and stays in the arena."""
    rng = np.random.default_rng(11)
    caps = three_rooms.wall_capsules()
    a = np.array([c[0] for c in caps], dtype=float)
    b = np.array([c[1] for c in caps], dtype=float)
    radius = np.array([c[2] for c in caps])
    local = np.array(config.robot.body)
    tol = config.sim.settle_m + 1e-3
    poses, worst, collisions = [], 0.0, 0
    with SimRobot(config, three_rooms) as robot:
        robot.reset(rng=rng, targets=random_target_order((1, 2, 3, 4, 5, 6), rng))
        w = robot.world
        for turn in rng.uniform(-90, 90, 10_000):
            robot.act(Action(float(turn), 0.25))
            worst = max(worst, world.penetration(w.space, w.shape))
            x, y = w.body.position
            poses.append((x, y, w.body.angle))
            collisions += w.touched
    x, y, angle = np.array(poses).T
    assert all(three_rooms.bounds.contains(*p) for p in zip(x, y, strict=True))
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    bodies = np.stack([x[:, None] + c * local[:, 0] - s * local[:, 1],
                       y[:, None] + s * local[:, 0] + c * local[:, 1]], axis=-1)
    gap = np.concatenate([_capsule_gap(bodies[k:k + 1000], a, b) for k in range(0, 10_000, 1000)])
    gap = (gap - radius).min(-1)
    k = int(gap.argmin())
    assert gap[k] > -tol, f"body {gap[k]:.4f} m into a wall after action {k} at {poses[k]}"
    assert worst <= tol
    assert 0 < collisions < 10_000  # the walk does meet walls (so the check is not vacuous)


def test_capsule_gap_helper_sees_overlaps():
    body = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)
    gap = _capsule_gap(
        body,
        np.array([[2.0, -5.0], [0.0, -5.0], [-0.2, 0.0]]),
        np.array([[2.0, 5.0], [0.0, 5.0], [0.2, 0.0]]),
    )
    assert gap.tolist() == pytest.approx([1.0, 0.0, 0.0])
    # a batch of bodies: each row is that body's gaps (the square moved by 3 m, then by -0.5)
    ends = (np.array([[2.0, -5.0], [0.0, -5.0], [-0.2, 0.0]]),
            np.array([[2.0, 5.0], [0.0, 5.0], [0.2, 0.0]]))
    batch = _capsule_gap(np.stack([body, body + [3.0, 0.0], body - [0.5, 0.0]]), *ends)
    assert batch.shape == (3, 3)
    assert batch[0].tolist() == pytest.approx([1.0, 0.0, 0.0])
    assert batch[1].tolist() == pytest.approx([0.0, 2.0, 1.8])
    assert batch[2].tolist() == pytest.approx([1.5, 0.0, 0.0])


def test_a_target_is_found_mid_action_and_the_next_appears(make_arena, make_sim):
    # target 1 is 0.316 m from the robot before and after the move, 0.29 m halfway
    arena = make_arena(
        targets=[
            {"id": 1, "x": 5.125, "y": 5.29, "radius": 0.3},
            {"id": 2, "x": 5.75, "y": 5.0, "radius": 0.3},
        ]
    )
    robot = make_sim(arena, targets=[1, 2])
    r0 = robot.sense()
    assert r0.active_target == 1 and r0.target_xy == (5.125, 5.29) and not r0.done
    robot.act(Action(0.0, 0.25))
    r1 = robot.sense()
    assert r1.targets_found == (1,) and r1.active_target == 2 and r1.target_xy == (5.75, 5.0)
    assert r1.target_phase_deg == pytest.approx(0.0) and r1.target_distance_m == pytest.approx(0.5)
    robot.act(Action(0.0, 0.25))
    r2 = robot.sense()
    assert r2.targets_found == (2,) and r2.done and r2.active_target is None
    assert r2.target_bearing_deg is None and not r2.target_detected
    robot.act(Action(0.0, 0.25))
    assert robot.sense().targets_found == ()


def test_unknown_target_in_the_sequence_is_a_config_error(make_arena, config):
    robot = SimRobot(config, make_arena())
    with pytest.raises(ConfigError, match="no target 7"):
        robot.reset(rng=np.random.default_rng(0), targets=[7])


@pytest.mark.parametrize(
    ("theta", "tx", "ty", "phase"),
    [(0, 6, 6, 45.0), (0, 6, 4, -45.0), (90, 4, 6, 45.0), (90, 6, 6, -45.0), (180, 4, 4, 45.0)],
)
def test_phase_is_positive_to_the_left(make_arena, make_sim, theta, tx, ty, phase):
    arena = make_arena(targets=[{"id": 1, "x": tx, "y": ty}])
    r = make_sim(arena, pose=Pose(5, 5, theta)).sense()
    assert r.target_detected
    assert r.target_phase_deg == pytest.approx(phase) == pytest.approx(r.target_bearing_deg)
    assert r.target_distance_m == pytest.approx(math.sqrt(2))


def test_target_sensor_range_cone_and_occlusion(make_arena, make_sim):
    behind = make_sim(make_arena(targets=[{"id": 1, "x": 3, "y": 5}])).sense()
    assert not behind.target_detected and behind.target_phase_deg is None
    assert behind.target_bearing_deg == pytest.approx(180.0)  # the reward still knows it
    far = make_sim(make_arena(targets=[{"id": 1, "x": 8.5, "y": 5}])).sense()
    assert not far.target_detected and far.target_distance_m is None
    walled = make_arena(targets=[{"id": 1, "x": 7, "y": 5}], walls=[{"points": [[6, 0], [6, 10]]}])
    assert make_sim(walled).sense().target_detected  # a sound source: walls do not block it
    occluding = ExperimentConfig(robot={"target": {"occluded": True}})
    hidden = make_sim(walled, cfg=occluding).sense()
    assert not hidden.target_detected and hidden.target_bearing_deg == pytest.approx(0.0)


def _rollout(config, arena, seed, n=150):
    rng = np.random.default_rng(seed)
    turns = np.random.default_rng(99).uniform(-90, 90, n)
    with SimRobot(config, arena) as robot:
        out = [robot.reset(rng=rng, targets=random_target_order((1, 2), rng))]
        for t in turns:
            robot.act(Action(float(t), 0.25))
            out.append(robot.sense())
    return out


def test_same_seed_and_actions_give_bitwise_identical_readings(make_arena):
    cfg = ExperimentConfig(robot={"sonar": {"noise_m": 0.02}})
    arena = make_arena(
        bounds={"xmin": 0, "ymin": 0, "xmax": 6, "ymax": 4},
        walls=[{"points": [[0, 0], [6, 0], [6, 4], [0, 4]], "closed": True}],
        obstacles=[{"type": "box", "x": 3, "y": 2, "w": 0.6, "h": 0.6}],
        targets=[{"id": 1, "x": 1, "y": 3}, {"id": 2, "x": 5, "y": 1}],
        starts={"S": {"x": 1.5, "y": 1.0}},
        moving={},  # random-heading moving target: uses the generator too
    )
    a, b = _rollout(cfg, arena, 3), _rollout(cfg, arena, 3)
    assert repr(a) == repr(b)  # repr of a float round-trips exactly
    c = _rollout(cfg, arena, 4)
    assert repr(a) != repr(c)
    assert any(r.collided for r in a)  # the run did meet walls


def test_reset_starts_afresh(make_arena, config):
    arena = make_arena(walls=[{"points": [[7, -4], [7, 14]]}])
    with SimRobot(config, arena) as robot:
        first = robot.reset(rng=np.random.default_rng(0))
        for _ in range(12):
            robot.act(Action(10.0, 0.25))
        again = robot.reset(rng=np.random.default_rng(0))
    assert again == first


def test_misuse_is_reported(make_arena, config):
    robot = SimRobot(config, make_arena())
    with pytest.raises(RobotClosedError, match="reset"):
        robot.sense()
    robot.reset(rng=np.random.default_rng(0))
    with pytest.raises(ValueError):
        robot.act(Action(float("nan"), 0.25))
    with pytest.raises(ValueError):
        robot.act(Action(0.0, -0.1))
    robot.close()
    with pytest.raises(RobotClosedError):
        robot.act(Action(0.0, 0.25))
    with pytest.raises(RobotClosedError):
        robot.reset(rng=np.random.default_rng(0))


def test_reset_refuses_a_pose_inside_a_wall(make_arena, config):
    robot = SimRobot(config, make_arena(walls=[{"points": [[7, -4], [7, 14]]}]))
    with pytest.raises(ValueError, match="overlaps walls\\[0\\]"):
        robot.reset(rng=np.random.default_rng(0), pose=Pose(6.8, 5, 0))


def test_reset_accepts_a_pose_touching_a_wall(make_arena, config):
    """A run resumes from where it stopped, possibly against a wall (face at 6.95)."""
    robot = SimRobot(config, make_arena(walls=[{"points": [[7, -4], [7, 14]]}]))
    r = robot.reset(rng=np.random.default_rng(0), pose=Pose(6.95 - 0.313 + 0.003, 5, 0))
    assert r.d_front == 0.15
    robot.act(Action(0.0, 0.25))
    assert robot.sense().pose.x <= 6.95 - 0.313 + 0.005


@pytest.mark.parametrize("fast", [True, False])
def test_pressing_on_a_wall_is_one_contact_event_and_leaving_and_touching_again_two(
        make_arena, config, fast):
    # wall along x = 7: 1.637 m of free run, then the nose is on it (see the test above)
    robot = SimRobot(config, make_arena(walls=[{"points": [[7, -4], [7, 14]]}]), fast=fast)
    robot.reset(rng=np.random.default_rng(0))
    contact, events = [], []

    def act(rotation_deg, forward_m):
        robot.act(Action(rotation_deg, forward_m))
        r = robot.sense()
        contact.append(r.collided)
        events.append(r.new_contact)

    for _ in range(10):  # six free actions, then pressed against the wall for four
        act(0.0, 0.25)
    assert contact == [False] * 6 + [True] * 4
    assert events == [False] * 6 + [True] + [False] * 3  # one contact, four actions in it
    act(180.0, 0.0)  # turn away on the spot (the corners may leave and touch the wall again)
    act(0.0, 0.5)  # away from the wall: out of contact
    assert contact[-1] is False and events[-1] is False
    before = sum(events)
    act(180.0, 0.0)
    for _ in range(5):  # back to the wall (0.81 m) and pressed on it: one more contact
        act(0.0, 0.25)
    back, first = contact[-5:], contact[-5:].index(True)
    assert back == [False] * first + [True] * (5 - first) and 5 - first >= 2
    assert events[-5:] == [False] * first + [True] + [False] * (4 - first)
    assert sum(events) == before + 1
    robot.close()


def test_leaving_and_touching_again_within_one_action_is_a_new_contact(make_arena, config):
    robot = SimRobot(config, make_arena(walls=[{"points": [[7, -4], [7, 14]]}]))
    robot.reset(rng=np.random.default_rng(0), pose=Pose(6.95 - 0.313, 5.0, 0.0))
    robot.act(Action(0.0, 0.1))  # placed touching: pressed on, the first contact
    first = robot.sense()
    assert first.collided and first.new_contact
    robot.act(Action(0.0, 0.1))  # still pressed: no new contact
    assert robot.sense().collided and not robot.sense().new_contact
    w = robot.world
    # one action's physics steps: back off out of contact, then drive into the wall again
    w.touched = w.began = False
    for _ in range(10):
        w.drive(-0.5, 0.0, config.sim.substep_s)
    assert not w.in_contact and not w.began
    for _ in range(25):
        w.drive(0.5, 0.0, config.sim.substep_s)
    assert w.in_contact and w.began and w.touched
