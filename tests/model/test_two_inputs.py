"""``sensing.inputs: two_obstacle`` (paper §2.3.2, Fig. 3(b)): only SN_L and SN_R reach the
lattice, into C(1,4) and C(4,1), and only they learn."""

import numpy as np
import pytest

from cnnav.config import ExperimentConfig
from cnnav.model.basins import X_CELL, Y_CELL, basins_map
from cnnav.model.controller import Controller
from cnnav.model.policies import LearnedPolicy
from cnnav.model.rdcnn import settler_for
from cnnav.robot.interface import Pose, Reading

SIX = ExperimentConfig()
TWO = ExperimentConfig.model_validate({"sensing": {"inputs": "two_obstacle"}})


def reading(rng) -> Reading:
    phase = float(rng.uniform(-80, 80))
    return Reading(
        d_front=float(rng.uniform(0.2, 5)), d_left=float(rng.uniform(0.2, 5)),
        d_right=float(rng.uniform(0.2, 5)), sonar=(5.0,) * 8, target_detected=True,
        target_phase_deg=phase, target_distance_m=float(rng.uniform(0.2, 3)),
        pose=Pose(1.0, 1.0, 0.0), target_bearing_deg=phase, target_xy=(2.0, 2.0),
        active_target=1, collided=False, new_contact=False, targets_found=(), done=False)


class Spy:
    """A settler that keeps every x1 it is given."""

    def __init__(self, cfg):
        self.real = settler_for(cfg.rdcnn)
        self.x1 = []

    def code(self, x1, x2):
        self.x1.append(np.array(x1))
        return self.real.code(x1, x2)


def run(cfg, steps=300, seed=0):
    spy = Spy(cfg)
    c = Controller(cfg, np.random.default_rng(seed), LearnedPolicy(), learning=True,
                   settler=spy)
    rng = np.random.default_rng(seed + 1)
    r = reading(rng)
    c.start(r)
    afferent = []
    for _ in range(steps):
        d = c.decide(r)
        r = reading(rng)
        afferent.append(c.observe(d, r).afferent)
    return c, spy, afferent


def test_only_the_corner_cells_get_initial_conditions():
    _, spy, _ = run(TWO, steps=50)
    for x1 in spy.x1:
        rest = x1.copy()
        rest[X_CELL], rest[Y_CELL] = 0.0, 0.0
        assert not rest.any()  # every other first-layer cell starts at 0
        assert x1[X_CELL] != 0 and x1[Y_CELL] != 0
    # the corners hold SN_L(L) and SN_R(R) (theta 0 at the first action: the stimuli)
    first_d = run(TWO, steps=1)[1].x1[0]
    c1 = Controller(TWO, np.random.default_rng(0), LearnedPolicy(), learning=True)
    st = c1.decide(reading(np.random.default_rng(1)))
    assert first_d[X_CELL] == pytest.approx(st.stimuli[1])
    assert first_d[Y_CELL] == pytest.approx(st.stimuli[2])
    # with six inputs the other stimulus cells are set too
    _, spy6, _ = run(SIX, steps=5)
    assert np.count_nonzero(spy6.x1[-1]) == 6  # (O is 0 before the first rotation)


def test_afferent_learning_touches_only_sn_l_and_sn_r():
    c, _, afferent = run(TWO)
    changed = np.flatnonzero(np.abs(c.theta).sum(axis=1))
    assert set(changed) == {1, 2}
    assert set(afferent) - {None} == {"L", "R"}
    # the same readings with six inputs train other SNs as well (the test can fail)
    c6, _, afferent6 = run(SIX)
    assert set(np.flatnonzero(np.abs(c6.theta).sum(axis=1))) - {1, 2}
    assert set(afferent6) - {None, "L", "R"}


def test_six_inputs_digest_is_the_one_of_models_written_before_the_option():
    import hashlib
    import json

    from cnnav.config import DIGEST_ADDED_FIELDS, MODEL_SECTIONS

    # every option added since (at its default) leaves the digest of older model files
    for section, added in DIGEST_ADDED_FIELDS.items():
        skip = set(MODEL_SECTIONS[section]) | set(added)
        dump = getattr(SIX, section).model_dump(mode="json", exclude=skip)
        old = hashlib.sha256(json.dumps(dump, sort_keys=True, separators=(",", ":")).encode())
        assert SIX.model_digest()[section] == old.hexdigest()
    old = SIX.model_digest()
    assert TWO.model_digest()["sensing"] != old["sensing"]
    assert TWO.model_digest()["rdcnn"] == old["rdcnn"]
    mono = ExperimentConfig.model_validate({"sensing": {"monotone": True}})
    simplex = ExperimentConfig.model_validate({"learning": {"weights": "simplex"}})
    assert mono.model_digest()["sensing"] != old["sensing"]
    assert simplex.model_digest()["learning"] != old["learning"]


def test_basins_with_all_zero_theta_are_the_untrained_map():
    untrained = basins_map(9, np.random.default_rng(3))
    zero = basins_map(9, np.random.default_rng(3), theta=np.zeros((6, 10)))
    assert np.array_equal(zero.codes, untrained.codes) and zero.learned
    # and a learned step does change it (the comparison can fail)
    theta = np.zeros((6, 10))
    theta[1, :5] = 2.0
    moved = basins_map(9, np.random.default_rng(3), theta=theta)
    assert not np.array_equal(moved.codes, untrained.codes)
