"""Checkpoints of a learn run (``checkpoint_every``): what they hold, and resuming from one."""

import json
import shutil

import pytest

from cnnav.config import load_config
from cnnav.errors import ConfigError
from cnnav.jobs.learn import LearnState, learn, load_resume, write_checkpoint
from cnnav.modelfile import load_model


@pytest.fixture(scope="module")
def runs(default_config_path, tmp_path_factory):
    """A run of 250 actions checkpointing every 100 (its decisions kept), and a run stopped at
    200 whose files are written as a finished run's."""
    tmp = tmp_path_factory.mktemp("ck")
    c = load_config(default_config_path, [f"output_dir={tmp}", "checkpoint_every=100",
                                          "learning.max_actions=250"])
    ck = tmp / "ck"
    ck.mkdir()
    states, decisions = [], []

    def watch(rec, result):
        decisions.append(rec.decision)
        f = ck / "state.json"
        states.append(json.loads(f.read_text())["step"] if f.exists() else None)

    full = learn(c, checkpoint_dir=ck, progress=watch)
    c200 = c.model_copy(update={"learning": c.learning.model_copy(update={"max_actions": 200})})
    stopped = learn(c200)
    at200 = tmp / "at200"
    write_checkpoint(at200, stopped.model, stopped.state)
    for d in (ck, at200):
        (d / "config.yaml").write_text(c.to_yaml())
    return c, ck, at200, full, states, decisions


def test_checkpoints_every_n_actions_are_what_a_run_stopped_there_writes(runs):
    c, ck, at200, full, states, decisions = runs
    # written after actions 100 and 200, none after 250 (in a thread: the checkpoint of
    # action 100 is there some time after it, by action 200 at the latest)
    assert states[:100] == [None] * 100 and set(states[100:]) <= {None, 100, 200}
    assert states == sorted(states, key=lambda s: s or 0) and 100 in states[100:201]
    assert json.loads((ck / "state.json").read_text())["step"] == 200
    for name in ("model.json", "state.json"):
        assert (ck / name).read_bytes() == (at200 / name).read_bytes()
    assert not list(ck.glob(".*.tmp"))
    state = json.loads((ck / "state.json").read_text())
    # the stop rule's window: the sigma of every action a pattern drove (not the bumper
    # reflex's)
    driven = [d.sigma * c.learning.lam for d in decisions[:200] if not d.reflex]
    assert state["step"] == 200 and state["sigma_window"] == driven and len(driven) < 200
    assert state["prev_reflex"] == decisions[199].reflex
    assert sum(p.count for p in load_model(ck / "model.json").patterns) == 200
    assert full.state.step == 250  # the run itself went on


def test_a_resumed_run_takes_the_action_the_run_would_have_taken(runs):
    """The checkpoint holds everything the controller and the simulator go on from: the
    learned state, the generator, the last reading and rotation, the stop rule's window; the
    first action after it is the uninterrupted run's, bit for bit."""
    c, ck, _, _, _, decisions = runs
    config, model, state = load_resume(ck, ["learning.max_actions=203"])
    assert (state.step, state.prev_rotation_deg) == (200, decisions[199].action.rotation_deg)
    seen = []
    out = learn(config, model=model, state=state, progress=lambda rec, res: seen.append(rec))
    assert out.summary.actions == 3 and out.state.step == 203 and seen[0].step == 200
    first, then = seen[0].decision, decisions[200]
    assert (first.code, first.noise, first.k, first.action) == (
        then.code, then.noise, then.k, then.action)
    assert first.rotations == then.rotations  # the optomotor term: A_F(t-1) was kept


def test_a_kill_between_the_model_and_the_state_is_recovered(runs, tmp_path):
    """A kill between the two replacements leaves model.json of the newer checkpoint and
    state.json of the older one; the newer state waits beside them and is taken."""
    _, ck, at200, full, _, _ = runs
    run = tmp_path / "run"
    shutil.copytree(at200, run)
    newer = tmp_path / "newer"
    write_checkpoint(newer, full.model, full.state)
    shutil.copy(newer / "model.json", run / "model.json")
    shutil.copy(newer / "state.json", run / ".state.json.x1y2.tmp")
    _, model, state = load_resume(run, ["learning.max_actions=300"])
    assert state == LearnState.from_json(json.loads((newer / "state.json").read_text()))
    assert state.step == 250 and model == full.model
    (run / ".state.json.x1y2.tmp").unlink()
    with pytest.raises(ConfigError, match="model_sha256: is not that of model.json"):
        load_resume(run, ["learning.max_actions=300"])
