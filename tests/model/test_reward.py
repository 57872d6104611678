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
