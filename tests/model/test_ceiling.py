"""The ceiling's contexts, its policy and its file."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cnnav.config import ExperimentConfig
from cnnav.errors import ConfigError
from cnnav.model.ceiling import context, context_names, n_contexts
from cnnav.model.policies import CeilingPolicy, make_policy
from cnnav.model.selection import PatternState
from cnnav.modelfile import CeilingFile, ceiling_digest, ceiling_text, load_ceiling
from cnnav.robot.interface import Pose, Reading

FRONT, PHASE = (0.6, 1.2), (30.0,)


def reading(d_front=5.0, phase=None):
    return Reading(d_front=d_front, d_left=5.0, d_right=5.0, sonar=(5.0,) * 8,
                   target_detected=phase is not None, target_phase_deg=phase,
                   target_distance_m=None if phase is None else 1.0, pose=Pose(0, 0, 0),
                   target_bearing_deg=0.0, target_xy=(1.0, 1.0), active_target=1,
                   collided=False, new_contact=False, targets_found=(), done=False)


def table(k=None):
    n = n_contexts(FRONT, PHASE)
    k = k or tuple((0.0, i / n, 1.0 - i / n) for i in range(n))
    return CeilingFile(arena="three_rooms", front_m=FRONT, phase_deg=PHASE, k=k)


def test_contexts_bin_the_front_range_and_the_target_sensor():
    assert n_contexts(FRONT, PHASE) == 9  # 3 front bins x (unheard, |p| < 30, |p| >= 30)
    assert context(0.3, None, FRONT, PHASE) == 0
    assert context(0.3, 10.0, FRONT, PHASE) == 1
    assert context(0.3, -45.0, FRONT, PHASE) == 2  # |p|
    assert context(0.6, None, FRONT, PHASE) == 3  # an edge belongs to the bin above
    assert context(5.0, 29.9, FRONT, PHASE) == 7
    assert context(5.0, 30.0, FRONT, PHASE) == 8
    names = context_names(FRONT, PHASE)
    assert len(names) == 9 and names[0] == "d_F<0.6 m, unheard"
    assert names[5] == "0.6<=d_F<1.2 m, |p|>=30" and names[8] == "d_F>=1.2 m, |p|>=30"


def test_the_ceiling_policy_reads_the_row_of_the_readings_context():
    t = table()
    p = make_policy("ceiling", ExperimentConfig(), t)
    assert isinstance(p, CeilingPolicy) and not p.learns and p.uses_ceiling
    e = PatternState(code=1, k=np.array([1.0, 0.0, 0.0]), sigma=0.1)  # never used
    for r, row in ((reading(0.3), 0), (reading(1.0, 40.0), 5), (reading(4.0, -5.0), 7)):
        np.testing.assert_array_equal(p.weights(e, r), t.k[row])
    with pytest.raises(ValueError, match="needs a ceiling table"):
        make_policy("ceiling", ExperimentConfig())


def test_a_ceiling_file_is_checked(tmp_path):
    with pytest.raises(ValueError, match="9 contexts"):
        table(k=((0.1, 0.2, 0.3),))
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        table(k=((0.0, 1.5, 0.0),) * 9)
    with pytest.raises(ValueError, match="increasing"):
        CeilingFile(arena="a", front_m=(1.2, 0.6), phase_deg=PHASE, k=((0, 0, 0),) * 9)
    path = tmp_path / "c.json"
    path.write_text(ceiling_text(table()))
    assert load_ceiling(path) == table() == load_ceiling(tmp_path / "c.json")
    bad = json.loads(path.read_text()) | {"format": "cnnav-model"}
    path.write_text(json.dumps(bad))
    with pytest.raises(ConfigError, match="not a cnnav ceiling file"):
        load_ceiling(path)
    with pytest.raises(ConfigError, match="no bundled ceiling table of that name"):
        load_ceiling("nosuch")
    with pytest.raises(ConfigError, match="not found"):
        load_ceiling(tmp_path / "nosuch.json")


def test_the_bundled_table_was_searched_with_the_default_settings():
    """cnnav/ceilings/three_rooms.json is compare's ceiling column: it must have been
    searched with the behaviours, robot and sim of the default config (else `cnnav ceiling
    --set ceiling.seed=100` again, and ship its ceiling.json)."""
    cfg = ExperimentConfig()
    t = load_ceiling(cfg.ceiling.table)
    assert t.settings_digest == ceiling_digest(cfg)
    assert (t.front_m, t.phase_deg) == (cfg.ceiling.front_m, cfg.ceiling.phase_deg)
    assert t.search["search_seeds"][0] >= 100  # validation seeds only
