import numpy as np
import pytest

from cnnav.config import ExperimentConfig
from cnnav.model.controller import Controller
from cnnav.model.policies import LearnedPolicy, make_policy
from cnnav.model.reward import COMPONENT_SN
from cnnav.model.sensing import sn_bin
from cnnav.robot.interface import Action, Pose, Reading

CFG = ExperimentConfig()


def reading(d_front=5.0, d_left=5.0, d_right=5.0, phase=None, bearing=30.0, theta=0.0,
            bumpers=0):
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
        bumpers=bumpers,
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


def test_a_front_bump_drives_the_escape_and_nothing_is_learned_from_it():
    c = learning_controller()
    for _ in range(3):
        c.observe(c.decide(reading()), reading())
    # pressed against a wall, the forward move blocked (moved_m 0): the escape
    bumped = reading(d_front=0.15, d_left=0.15, d_right=1.3, phase=36.0, bumpers=1 << 9)
    from dataclasses import replace

    sliding = replace(bumped, moved_m=0.25)  # the same bump, the move done: no escape
    assert not c.decide(sliding).reflex
    d = c.decide(bumped)
    esc = CFG.behaviours.bumper
    assert d.reflex and d.action == Action(-esc.turn_deg, 0.0, esc.reverse_m)
    assert d.noise == (0.0, 0.0, 0.0)
    e = d.entry
    k, sigma, b, theta, m = e.k.copy(), e.sigma, e.b, c.theta.copy(), c.m
    out = c.observe(d, reading(d_front=0.15, d_left=0.5, bearing=80.0))  # DRF < 0
    assert out.drf < 0 and not out.efferent and out.afferent is None
    np.testing.assert_array_equal(e.k, k)
    assert (e.sigma, e.b) == (sigma, b)
    np.testing.assert_array_equal(c.theta, theta)
    assert c.m == pytest.approx(m * CFG.sensing.aging)  # m ages with every action
    assert c.prev_rotation == -esc.turn_deg  # the optomotor term sees the escape's turn
    # the same reading without the reflex: the pattern's modulation drives, and learns
    cfg = CFG.model_copy(update={"behaviours": CFG.behaviours.model_copy(update={
        "bumper": esc.model_copy(update={"enabled": False})})})
    off = Controller(cfg, np.random.default_rng(0), LearnedPolicy(), learning=True)
    off.start(reading())
    d = off.decide(bumped)
    assert not d.reflex and d.action.reverse_m == 0.0 and d.noise != (0.0, 0.0, 0.0)


def test_the_sigma_stop_rule_leaves_the_reflexs_actions_out():
    from cnnav.phases import LearningStop, PhaseResult

    c = learning_controller()
    cfg = CFG.learning.model_copy(update={"stop_window": 3, "stop_sigma": 10.0})
    stop = LearningStop(cfg)
    res = PhaseResult()
    for bumpers, want in ((1 << 11, None), (0, None), (1 << 11, None), (0, None),
                          (0, "sigma")):
        d = c.decide(reading(bumpers=bumpers))
        rec = type("Rec", (), {"decision": d})()
        assert stop(rec, res) == want
        c.observe(d, reading())
    assert len(stop.window[0]) == 3


def _with(section: str, **values) -> ExperimentConfig:
    part = getattr(CFG, section)
    return CFG.model_copy(update={section: part.model_copy(update=values)})


def test_the_action_phase_is_drawn_at_first_occurrence_added_and_learned():
    cfg = _with("learning", phase_deg=20.0)
    c = Controller(cfg, np.random.default_rng(0), LearnedPolicy(), learning=True)
    c.start(reading())
    phases = []
    for d_left in np.linspace(0.3, 5.0, 40):  # many readings, many patterns
        d = c.decide(reading(d_left=float(d_left), phase=10.0))
        if d.new_pattern:
            phases.append(d.entry.phase)
        a_o, a_a, a_p = d.rotations
        w = np.add(d.k, d.noise)
        want = w[0] * a_o + w[1] * a_a + w[2] * a_p + d.phase + d.phase_noise
        assert d.action.rotation_deg == pytest.approx(min(max(want, -90.0), 90.0))
        assert d.phase == d.entry.phase and d.phase_noise != 0.0
        before = d.entry.phase
        out = c.observe(d, reading(d_left=float(d_left), phase=5.0))
        moved = before + cfg.learning.eps * d.phase_noise if out.efferent else before
        assert d.entry.phase == pytest.approx(moved)
    assert len(phases) > 3 and all(-20.0 <= p <= 20.0 for p in phases)
    assert len(set(phases)) == len(phases)  # drawn per pattern
    # without it: no phase, and the generator's stream is the one of before
    plain = learning_controller()
    assert plain.decide(reading()).phase == 0.0
    a, b = learning_controller(), learning_controller()
    b.config = _with("learning", phase_deg=0.0)
    assert a.decide(reading()).action == b.decide(reading()).action


def test_below_baseline_perturbs_the_sns_when_drf_falls_under_the_patterns_average():
    cfg = _with("sensing", afferent="below_baseline")
    for trigger, rule in (("negative", CFG), ("below_baseline", cfg)):
        c = Controller(rule, np.random.default_rng(0), LearnedPolicy(), learning=True)
        c.start(reading())
        d = c.decide(reading(d_left=3.0))
        d.entry.b = 5.0  # this pattern usually gains 5
        out = c.observe(d, reading(d_left=3.0, bearing=29.0))  # a small gain, below 5
        assert out.drf > 0
        assert (out.afferent is not None) == (trigger == "below_baseline")


class StubGround:
    """A task ground truth of a fixed progress per action [m]."""

    def __init__(self, progress_m):
        self.progress = progress_m
        self.calls = []

    def progress_m(self, before, after):
        self.calls.append((before, after))
        return self.progress


TASK = CFG.model_copy(update={"learning": CFG.learning.model_copy(update={"signal": "task"})})


def test_learning_from_the_task_reward_needs_its_ground_truth():
    with pytest.raises(ValueError, match="learning.signal task needs"):
        Controller(TASK, np.random.default_rng(0), LearnedPolicy(), learning=True)
    # testing (no learning) needs none, and computes no task reward
    c = Controller(TASK, np.random.default_rng(0), LearnedPolicy())
    c.start(reading())
    assert c.observe(c.decide(reading()), reading()).task is None


@pytest.mark.parametrize("progress, moves", [(0.5, True), (-0.5, False)])
def test_the_task_signal_drives_eq5_the_baseline_and_the_afferent_rule(progress, moves):
    """With learning.signal task the motor map moves k when the task reward (here the
    progress minus the step cost, whatever DRF says) beats b_q, b_q follows it, and the
    afferent rule perturbs an SN when it is negative."""
    ground = StubGround(progress)
    c = Controller(TASK, np.random.default_rng(1), LearnedPolicy(), learning=True, task=ground)
    c.start(reading())
    before = reading(bearing=0.0)
    d = c.decide(before)
    k0, theta0 = d.entry.k.copy(), c.theta.copy()
    after = reading(bearing=90.0)  # RF falls: DRF < 0
    out = c.observe(d, after)
    assert ground.calls == [(before, after)]
    assert out.drf < 0 and out.task == pytest.approx(progress - 0.01)
    assert out.efferent is moves
    assert np.array_equal(d.entry.k, k0) is not moves
    assert d.entry.b == pytest.approx(0.1 * out.task)  # b_q <- b_q + beta (signal - b_q)
    assert (out.afferent is not None) is (not moves)
    assert np.array_equal(c.theta, theta0) is moves


def test_the_drf_signal_computes_no_task_reward_and_learns_from_drf():
    c = learning_controller(1)
    d = c.decide(reading(bearing=0.0))
    out = c.observe(d, reading(bearing=90.0))
    assert out.task is None and not out.efferent and d.entry.b == pytest.approx(0.1 * out.drf)
