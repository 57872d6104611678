import pytest

from cnnav.config import BehaviourConfig, BumperReflexConfig, SonarConfig
from cnnav.model.behaviours import (
    avoidance,
    bumper_escape,
    final_action,
    optomotor,
    phonotaxis,
)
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


def test_bumper_escape_backs_off_and_turns_away_from_the_pressed_side():
    cfg = BumperReflexConfig(reverse_m=0.15, turn_deg=45.0)  # not the defaults
    seg = lambda *i: sum(1 << (9 + k) for k in i)  # noqa: E731 - front segments
    assert bumper_escape(0, 1.0, 1.0, cfg, 5) is None  # nothing pressed
    assert bumper_escape(1 << 3, 1.0, 1.0, cfg, 5) is None  # the rear bumper alone
    assert bumper_escape(seg(0, 1), 5.0, 0.2, cfg, 5) == (-45.0, 0.15)  # left: turn right
    assert bumper_escape(seg(4), 0.2, 5.0, cfg, 5) == (45.0, 0.15)  # right: turn left
    # the middle, or both sides: towards the freer sonar side
    assert bumper_escape(seg(2), 2.0, 1.0, cfg, 5) == (45.0, 0.15)
    assert bumper_escape(seg(0, 1, 2, 3, 4), 1.0, 2.0, cfg, 5) == (-45.0, 0.15)
    # wedged, front and rear: no room behind, it only turns
    assert bumper_escape(seg(0) | 1 << 3, 1.0, 1.0, cfg, 5) == (-45.0, 0.0)
    # right after an escape: the same way on (a corner), the other way if it was wedged
    assert bumper_escape(seg(4), 0.2, 5.0, cfg, 5, -45.0, -44.0) == (-45.0, 0.15)
    assert bumper_escape(seg(4), 0.2, 5.0, cfg, 5, -45.0, -3.0) == (45.0, 0.15)
    # only when the bump stopped the robot: it drove under blocked_frac of its move
    assert bumper_escape(seg(2), 2.0, 1.0, cfg, 5, moved_frac=0.19) == (45.0, 0.15)
    assert bumper_escape(seg(2), 2.0, 1.0, cfg, 5, moved_frac=0.6) is None
    every = cfg.model_copy(update={"blocked_frac": 1.0})
    assert bumper_escape(seg(2), 2.0, 1.0, every, 5, moved_frac=0.99) == (45.0, 0.15)
    off = BumperReflexConfig(enabled=False)
    assert bumper_escape(seg(2), 1.0, 1.0, off, 5) is None
