import pytest

from cnnav.config import BehaviourConfig, SonarConfig
from cnnav.model.behaviours import avoidance, final_action, optomotor, phonotaxis
from cnnav.model.stimuli import scale_distance, scale_phase, scale_rotation, scale_target_distance

B, S = BehaviourConfig(), SonarConfig()


def test_optomotor_and_phonotaxis():
    assert optomotor(30.0) == -30.0
    assert phonotaxis(None) == 0.0
    assert phonotaxis(120.0) == 90.0 and phonotaxis(-20.0) == -20.0


def test_avoidance_turns_away_from_obstacles():
    assert avoidance(5, 5, 5, B, S) == pytest.approx(0.0)
    assert avoidance(5, 0.4, 5, B, S) < 0  # wall on the left -> turn right
    assert avoidance(5, 5, 0.4, B, S) > 0  # wall on the right -> turn left
    # wall ahead: turn towards the freer side
    assert avoidance(0.3, 2.0, 1.0, B, S) > 0
    assert avoidance(0.3, 1.0, 2.0, B, S) < 0
    assert abs(avoidance(0.15, 5, 5, B, S)) == pytest.approx(90.0)  # clipped


def test_final_action_is_clipped():
    assert final_action((0.5, 0.5, 0.5), (10.0, 20.0, 30.0), 90.0) == pytest.approx(30.0)
    assert final_action((1.0, 1.0, 1.0), (80.0, 80.0, 0.0), 90.0) == 90.0


def test_stimulus_scaling():
    assert scale_distance(5.0) == 1.0 and scale_distance(9.0) == 1.0
    assert scale_distance(0.0) == pytest.approx(2 * 0.15 / 5 - 1)
    assert scale_distance(2.5) == pytest.approx(0.0)
    assert scale_target_distance(None) == 1.0 and scale_target_distance(1.5) == pytest.approx(0.0)
    assert scale_phase(None) == 0.0 and scale_phase(45.0) == 0.5 and scale_phase(-200.0) == -1.0
    assert scale_rotation(-45.0) == -0.5 and scale_rotation(180.0) == 1.0
