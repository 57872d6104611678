import numpy as np
import pytest

from cnnav.config import ExperimentConfig
from cnnav.model.controller import Controller
from cnnav.model.policies import LearnedPolicy, make_policy
from cnnav.model.reward import COMPONENT_SN
from cnnav.model.sensing import sn_bin
from cnnav.robot.interface import Action, Pose, Reading

CFG = ExperimentConfig()


def reading(d_front=5.0, d_left=5.0, d_right=5.0, phase=None, bearing=30.0, theta=0.0):
    return Reading(
        d_front=d_front,
        d_left=d_left,
        d_right=d_right,
        sonar=(5.0,) * 8,
        target_detected=phase is not None,
        target_phase_deg=phase,
        target_distance_m=1.0 if phase is not None else None,
        pose=Pose(1.0, 1.0, theta),
        target_bearing_deg=bearing,
        target_xy=(2.0, 2.0),
        active_target=1,
        collided=False,
        new_contact=False,
        targets_found=(),
        done=False,
    )


def learning_controller(seed=0):
    c = Controller(CFG, np.random.default_rng(seed), LearnedPolicy(), learning=True)
    c.start(reading())
    return c


def test_afferent_update_only_when_drf_negative_and_only_in_the_chosen_sn_and_bin():
    changes = 0
    for seed in range(30):
        c = learning_controller(seed)
        d = c.decide(reading(d_left=3.0))
        before = c.theta.copy()
        # the left pair came close: the L component has the largest weighted decrease
        out = c.observe(d, reading(d_left=0.3, bearing=30.0))
        assert out.drf < 0 and out.afferent == "L"
        diff = np.argwhere(c.theta != before)
        assert len(diff) <= 1
        if len(diff):
            changes += 1
            sn = COMPONENT_SN["L"]
            assert tuple(diff[0]) == (sn, int(sn_bin(d.stimuli[sn])))
        assert np.abs(c.theta).max() <= 3.0
    assert changes == 30  # |rnd| < m keeps theta inside [-3, 3] from 0: always applied


def test_no_afferent_update_when_drf_is_not_negative():
    c = learning_controller()
    d = c.decide(reading(d_left=0.5, bearing=60.0))
    before = c.theta.copy()
    out = c.observe(d, reading(d_left=4.0, bearing=0.0))  # freer and facing the target
    assert out.drf > 0 and out.afferent is None
    np.testing.assert_array_equal(c.theta, before)


def test_m_ages_every_action_and_sigma_decays_per_use():
    c = learning_controller()
    for _ in range(10):
        d = c.decide(reading())
        c.observe(d, reading())
    assert c.m == pytest.approx(0.5 * 0.999**10)
    e = c.patterns.get(d.code)
    assert e.sigma == pytest.approx(CFG.learning.sigma0 * 0.99**e.count)


def test_learning_noise_only_while_learning():
    rng = np.random.default_rng(0)
    learner = Controller(CFG, rng, LearnedPolicy(), learning=True)
    learner.start(reading())
    assert np.any(np.asarray(learner.decide(reading()).noise) != 0)
    tester = Controller(CFG, np.random.default_rng(0), LearnedPolicy(), learning=False)
    tester.start(reading())
    d = tester.decide(reading(d_left=0.5))
    assert np.all(np.asarray(d.noise) == 0)
    before = tester.theta.copy()
    tester.observe(d, reading(d_left=0.2))
    np.testing.assert_array_equal(tester.theta, before)
    assert tester.m == CFG.sensing.m0


def test_fixed_policy_uses_the_papers_weights():
    c = Controller(CFG, np.random.default_rng(0), make_policy("fixed", CFG))
    c.start(reading())
    d = c.decide(reading(d_left=0.6, phase=40.0))
    np.testing.assert_allclose(d.k, [0.05, 0.35, 0.2])
    a_o, a_a, a_p = d.rotations
    assert d.action.rotation_deg == pytest.approx(0.05 * a_o + 0.35 * a_a + 0.2 * a_p)
    with pytest.raises(ValueError, match="fixed policy does not learn"):
        Controller(CFG, np.random.default_rng(0), make_policy("fixed", CFG), learning=True)
    with pytest.raises(ValueError, match="random policy does not learn"):
        Controller(CFG, np.random.default_rng(0), make_policy("random", CFG), learning=True)


def test_decision_carries_the_action_and_the_entry_that_observe_updates():
    c = learning_controller()
    d = c.decide(reading(d_left=3.0))
    assert d.action == Action(d.action.rotation_deg, CFG.behaviours.forward_m)
    assert d.entry is c.patterns.get(d.code)
    assert d.sigma == d.entry.sigma and d.entry.count == 0
    c.observe(d, reading(d_left=0.3))
    assert d.entry.count == 1 and d.entry.sigma == pytest.approx(d.sigma * CFG.learning.lam)
    assert c.prev_rotation == d.action.rotation_deg
    assert not hasattr(c, "_entry")


def test_forward_move_comes_from_the_config():
    cfg = CFG.model_copy(
        update={"behaviours": CFG.behaviours.model_copy(update={"forward_m": 0.4})}
    )
    c = Controller(cfg, np.random.default_rng(0), make_policy("random", cfg))
    c.start(reading())
    assert c.decide(reading()).action.forward_m == 0.4


def test_a_learned_policy_starts_from_its_model():
    c = learning_controller()
    for _ in range(5):
        c.observe(c.decide(reading()), reading(d_left=0.4))
    model = c.model()
    t = Controller(CFG, np.random.default_rng(1), LearnedPolicy(model))
    np.testing.assert_array_equal(t.theta, c.theta)
    assert t.m == c.m and t.patterns.codes() == c.patterns.codes()
    # a fresh policy ignores the model: identity sensing neurons, no patterns
    f = Controller(CFG, np.random.default_rng(1), make_policy("fixed", CFG, model))
    assert len(f.patterns) == 0 and f.m == CFG.sensing.m0


def test_controllers_share_the_settler_of_their_parameters():
    # the ETD factors (16 matrix exponentials) are built once per parameter set and process
    a = Controller(CFG, np.random.default_rng(0), LearnedPolicy())
    b = Controller(CFG, np.random.default_rng(1), make_policy("fixed", CFG))
    assert a.settle is b.settle
    other = CFG.model_copy(update={"rdcnn": CFG.rdcnn.model_copy(update={"dt": 0.1})})
    assert Controller(other, np.random.default_rng(0), LearnedPolicy()).settle is not a.settle
