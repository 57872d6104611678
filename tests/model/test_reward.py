import math

import pytest

from cnnav.config import RewardConfig
from cnnav.model.reward import COMPONENT_SN, obstacle_term, reward, worst_component

CFG = RewardConfig()


def test_terms():
    r = reward(45.0, (1.0, 1.0, 1.0), -90.0, 90.0, CFG)
    assert r.rf_o == pytest.approx(-0.5)
    assert r.rf_p == pytest.approx(-0.5)
    assert r.r_f == pytest.approx(-math.exp(-16))
    assert r.rf == pytest.approx(1 * -0.5 + 10 * 3 * -math.exp(-16) + 10 * -0.5)
    assert obstacle_term(-1.0) == pytest.approx(-1.0)
    # no active target: the phonotaxis term is 0; the sign of the rotation does not matter
    r2 = reward(-45.0, (-1.0, 0.0, 1.0), None, 90.0, CFG)
    assert r2.rf_p == 0.0 and r2.rf_o == pytest.approx(-0.5)
    assert r2.rf_a == pytest.approx(-1.0 - math.exp(-8) - math.exp(-16))


def test_worst_component_is_the_largest_weighted_decrease():
    before = reward(0.0, (1.0, 1.0, 1.0), 10.0, 90.0, CFG)
    # the left pair got close: weighted drop 10 * (exp(-16) - exp(-8 * 0.5))
    after = reward(5.0, (1.0, -0.5, 1.0), 10.0, 90.0, CFG)
    assert worst_component(after, before, CFG) == "L"
    # turning a lot (h_o = 1) vs the phase growing by 90 deg (h_p = 10): the phase wins
    after = reward(90.0, (1.0, 1.0, 1.0), 100.0, 90.0, CFG)
    assert worst_component(after, before, CFG) == "p"
    assert COMPONENT_SN == {"o": 4, "F": 0, "L": 1, "R": 2, "p": 5}


def test_reading_reward_scales_the_sonar_pairs_and_takes_the_true_bearing():
    from cnnav.config import ExperimentConfig
    from cnnav.model.reward import reading_reward
    from cnnav.robot.interface import Pose, Reading

    cfg = ExperimentConfig()
    r = Reading(d_front=0.1, d_left=2.5, d_right=9.0, sonar=(5.0,) * 8, target_detected=False,
                target_phase_deg=None, target_distance_m=None, pose=Pose(0, 0, 0),
                target_bearing_deg=-120.0, target_xy=(1.0, 1.0), active_target=1,
                collided=False, new_contact=False, targets_found=(), done=False)
    # front clipped to min_m 0.15 -> 2*0.15/5 - 1; left 2.5 -> 0; right clipped to 5 -> 1
    expected = reward(30.0, (2 * 0.15 / 5 - 1, 0.0, 1.0), -120.0, 90.0, cfg.reward)
    assert reading_reward(30.0, r, cfg) == expected
    assert reading_reward(30.0, r, cfg).rf_p == pytest.approx(-120 / 180)
