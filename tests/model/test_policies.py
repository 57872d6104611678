import numpy as np
import pytest

from cnnav.config import ExperimentConfig
from cnnav.model.controller import Controller
from cnnav.model.policies import (
    POLICIES,
    CeilingPolicy,
    FixedPolicy,
    LearnedPolicy,
    LearnedTaskPolicy,
    OraclePolicy,
    RandomPolicy,
    make_policy,
)
from cnnav.model.selection import PatternState
from cnnav.robot.interface import Pose, Reading

CFG = ExperimentConfig()


def entry(k=(0.2, 0.5, 0.3)):
    return PatternState(code=7, k=np.array(k), sigma=0.1)


def reading(d_left=5.0):
    return Reading(
        d_front=5.0,
        d_left=d_left,
        d_right=5.0,
        sonar=(5.0,) * 8,
        target_detected=True,
        target_phase_deg=30.0,
        target_distance_m=1.0,
        pose=Pose(1.0, 1.0, 0.0),
        target_bearing_deg=30.0,
        target_xy=(2.0, 2.0),
        active_target=1,
        collided=False,
        new_contact=False,
        targets_found=(),
        done=False,
    )


def test_registry_names_the_classes():
    assert POLICIES == {"learned": LearnedPolicy, "learned-task": LearnedTaskPolicy,
                        "fixed": FixedPolicy, "random": RandomPolicy,
                        "ceiling": CeilingPolicy, "oracle": OraclePolicy}
    for name, cls in POLICIES.items():
        assert cls.name == name
        if not cls.uses_ceiling:
            assert isinstance(make_policy(name, CFG), cls)
    with pytest.raises(ValueError, match="greedy"):
        make_policy("greedy", CFG)


def test_learned_policy_uses_the_entrys_weights_learns_and_keeps_its_model():
    p = make_policy("learned", CFG)
    e = entry()
    assert p.weights(e, reading()) is e.k  # the motor map's own k, which learning moves
    assert p.learns and p.uses_model and p.model is None
    model = Controller(CFG, np.random.default_rng(0), p).model()
    assert make_policy("learned", CFG, model).model is model


def test_fixed_policy_gives_the_configs_weights_for_every_pattern():
    p = make_policy("fixed", CFG)
    f = CFG.behaviours.fixed
    for k in ((0.2, 0.5, 0.3), (1.0, 0.0, 0.0)):
        np.testing.assert_array_equal(p.weights(entry(k), reading()), [f.k_o, f.k_a, f.k_p])
    assert not p.learns and not p.uses_model and p.model is None


def test_random_policy_uses_each_patterns_fresh_weights_and_no_model():
    p = make_policy("random", CFG, model=object())  # a model is not used
    e = entry((0.1, 0.1, 0.8))
    np.testing.assert_array_equal(p.weights(e, reading()), [0.1, 0.1, 0.8])
    assert not p.learns and not p.uses_model and p.model is None


def test_random_and_fixed_draw_the_same_numbers_but_act_differently():
    """Both create every pattern's entry (one simplex draw each): the same generator state
    after each step, so episodes of the two policies stay comparable draw for draw."""
    out = {}
    for name in ("random", "fixed"):
        rng = np.random.default_rng(3)
        c = Controller(CFG, rng, make_policy(name, CFG))
        c.start(reading())
        d = c.decide(reading(d_left=0.6))
        out[name] = (d, rng.bit_generator.state["state"]["state"])
    (dr, sr), (df, sf) = out["random"], out["fixed"]
    assert sr == sf and dr.code == df.code
    np.testing.assert_array_equal(dr.k, dr.entry.k)
    assert dr.action.rotation_deg != df.action.rotation_deg
