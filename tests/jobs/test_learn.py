import json

import numpy as np
import pytest

from cnnav.config import load_config
from cnnav.jobs.learn import LearnSummary, _curves_csv, learn, run_learn
from cnnav.modelfile import load_model, save_model


def cfg(default_config_path, tmp_path, *sets):
    return load_config(default_config_path, [f"output_dir={tmp_path}", *sets])


def test_same_seed_gives_identical_model(default_config_path, tmp_path):
    c = cfg(default_config_path, tmp_path, "learning.max_actions=300", "seed=4")
    a, b = learn(c), learn(c)
    bytes_a = save_model(a.model, tmp_path / "a.json").read_bytes()
    assert bytes_a == save_model(b.model, tmp_path / "b.json").read_bytes()
    assert _curves_csv(a.curves) == _curves_csv(b.curves)
    assert a.state.rng == b.state.rng and a.state.pose == b.state.pose
    c2 = cfg(default_config_path, tmp_path, "learning.max_actions=300", "seed=5")
    d = learn(c2)
    assert bytes_a != save_model(d.model, tmp_path / "d.json").read_bytes()


def test_learning_improves_on_its_own_start_and_the_summary_adds_up(default_config_path, tmp_path):
    c = cfg(default_config_path, tmp_path, "learning.max_actions=4000", "seed=0")
    o = learn(c)
    s, r = o.summary, o.result
    first, last = s.per_1000_actions[0], s.per_1000_actions[-1]
    assert last.collisions < 0.85 * first.collisions
    assert last.mean_rf > first.mean_rf
    assert (s.actions, s.total_actions, s.collisions) == (4000, 4000, r.collisions)
    assert s.targets_found == s.total_targets_found == len(r.targets_found)
    assert s.patterns == len(o.model.patterns) and s.figures == ()
    assert [w.start for w in s.per_1000_actions] == [0, 1000, 2000, 3000]
    assert [w.actions for w in s.per_1000_actions] == [1000] * 4
    assert sum(w.collisions for w in s.per_1000_actions) == s.collisions
    assert sum(w.targets for w in s.per_1000_actions) == s.targets_found
    assert sum(w.new_patterns for w in s.per_1000_actions) == s.patterns
    assert (o.state.step, o.state.collisions) == (4000, s.collisions)
    # collisions are contact events; the actions in contact, a second count, are more
    assert s.contact_actions == r.contact_actions == o.state.contact_actions
    assert sum(w.contact_actions for w in s.per_1000_actions) == s.contact_actions
    assert s.contact_actions == int(o.curves.collided.sum()) > s.collisions
    assert s.collisions == int(o.curves.new_contact.sum()) > 0
    assert all(w.contact_actions >= w.collisions for w in s.per_1000_actions)
    csv = _curves_csv(o.curves).splitlines()
    assert csv[0] == "start,actions,new_patterns,targets,collisions,contact_actions,mean_rf,mean_sigma"
    assert sum(int(line.split(",")[4]) for line in csv[1:]) == s.collisions
    assert sum(int(line.split(",")[5]) for line in csv[1:]) == s.contact_actions
    old = {k: v for k, v in s.to_json().items() if k != "contact_actions"}  # an older summary
    assert LearnSummary.from_json(old).contact_actions is None
    assert s.actions_per_s == pytest.approx(s.actions / s.wall_s)
    assert LearnSummary.from_json(json.loads(json.dumps(s.to_json()))) == s


def test_stop_rules(default_config_path, tmp_path):
    c = cfg(default_config_path, tmp_path, "learning.stop_targets=1")
    s = learn(c).summary
    assert s.stop_reason == "targets" and s.targets_found == 1
    c = cfg(default_config_path, tmp_path, "learning.stop_sigma=0.9", "learning.stop_window=20")
    s = learn(c).summary
    assert s.stop_reason == "sigma" and s.actions < 15000
    assert s.mean_sigma_last_window < 0.9
    c = cfg(default_config_path, tmp_path, "learning.max_actions=50")
    s = learn(c).summary
    assert s.stop_reason == "max_actions" and s.actions == 50


def test_ctrl_c_saves_what_is_done_and_every_file(default_config_path, tmp_path, no_figures):
    """The figures of an interrupted run: test_learn_sigint.py (a real SIGINT)."""
    c = cfg(default_config_path, tmp_path, "learning.max_actions=5000")

    def interrupt(rec, result):
        if rec.step == 199:
            raise KeyboardInterrupt

    path, s = run_learn(c, tmp_path / "run", progress=interrupt, log=False)
    assert s.stop_reason == "interrupted" and s.actions == 200
    assert json.loads((path / "manifest.json").read_text())["status"] == "interrupted"
    model = load_model(path / "model.json")
    assert sum(p.count for p in model.patterns) == 200
    assert json.loads((path / "summary.json").read_text()) == s.to_json()
    state = json.loads((path / "state.json").read_text())
    assert state["format"] == "cnnav-learn-state" and state["step"] == 200
    lines = (path / "curves.csv").read_text().splitlines()
    assert lines[0].startswith("start,actions,") and len(lines) == 1 + 2  # 2 windows of 100


def test_resume_continues_the_run(default_config_path, tmp_path, no_figures):
    c = cfg(default_config_path, tmp_path, "learning.max_actions=300")
    first, s1 = run_learn(c, tmp_path / "one", log=False)
    second, s2 = run_learn(
        None,
        tmp_path / "two",
        resume=first,
        resume_overrides=["learning.max_actions=500"],
        log=False,
    )
    assert s2.actions == 200 and s2.total_actions == 500
    assert s2.total_targets_found == s1.targets_found + s2.targets_found
    m1, m2 = load_model(first), load_model(second)
    assert sum(p.count for p in m2.patterns) == 500
    assert m2.sensing.m == pytest.approx(m1.sensing.m * 0.999**200)
    codes1 = {p.code for p in m1.patterns}
    assert codes1 <= {p.code for p in m2.patterns}
    manifest = json.loads((second / "manifest.json").read_text())
    assert manifest["resumed_from"] == str(first) and manifest["first_step"] == 300
    # nothing left to do: a clear error
    from cnnav.errors import ConfigError

    with pytest.raises(ConfigError) as e:  # the model's sections cannot change on the way
        run_learn(
            None,
            tmp_path / "four",
            resume=first,
            log=False,
            resume_overrides=["learning.max_actions=500", "learning.eps=0.2"],
        )
    assert e.value.problems == [
        f"{first / 'model.json'}: learned with a different config (section learning differs "
        "from this config); --resume continues with the run's own config.yaml: --set must "
        "leave these sections as they are"
    ]
    assert not (tmp_path / "four").exists()
    with pytest.raises(ConfigError, match="max_actions"):
        run_learn(None, tmp_path / "three", resume=second, log=False)
    assert np.isfinite(s2.wall_s)
    # learn() continuing in memory from the first run's model and state does the same
    o1 = learn(c)
    o2 = learn(
        c.model_copy(update={"learning": c.learning.model_copy(update={"max_actions": 500})}),
        model=o1.model,
        state=o1.state,
    )
    assert (
        save_model(o2.model, tmp_path / "m.json").read_bytes()
        == (second / "model.json").read_bytes()
    )


def _counts(info):
    return {c["topic"]: c["messages"] for c in info["channels"]}


def test_learn_log_holds_every_action_also_after_ctrl_c(default_config_path, tmp_path):
    from cnnav.recording.inspect import log_info

    c = cfg(default_config_path, tmp_path, "learning.max_actions=120")
    learn(c, log_path=tmp_path / "full.mcap")
    info = log_info(tmp_path / "full.mcap")
    assert info["complete"] and _counts(info)["/metrics"] == 120
    # log times are simulated time: the last message is at the run's simulated end
    assert 0 < info["end_s"] < 1000

    def interrupt(rec, result):
        if rec.step == 49:
            raise KeyboardInterrupt

    c = cfg(default_config_path, tmp_path, "learning.max_actions=5000")
    s = learn(c, log_path=tmp_path / "cut.mcap", progress=interrupt).summary
    info = log_info(tmp_path / "cut.mcap")
    assert s.stop_reason == "interrupted"
    assert info["complete"] and _counts(info)["/metrics"] == 50


def test_learning_from_the_task_reward_is_seeded_and_learns_otherwise(default_config_path,
                                                                     tmp_path):
    """``learning.signal: task``: the arena's geodesic field is the ground truth; the same
    seed gives the same model, and the task reward makes another one than DRF does."""
    from cnnav.jobs.learn import task_ground
    from cnnav.robot.geodesic import GeodesicField
    from cnnav.robot.placement import load_placed_arena

    c = cfg(default_config_path, tmp_path, "learning.max_actions=300", "seed=4")
    t = c.model_copy(update={"learning": c.learning.model_copy(update={"signal": "task"})})
    arena = load_placed_arena(c.arena, c.robot.body)
    assert task_ground(c, arena) is None and isinstance(task_ground(t, arena), GeodesicField)
    a, b, d = learn(t), learn(t), learn(c)
    bytes_a = save_model(a.model, tmp_path / "a.json").read_bytes()
    assert bytes_a == save_model(b.model, tmp_path / "b.json").read_bytes()
    assert bytes_a != save_model(d.model, tmp_path / "d.json").read_bytes()
    assert a.model.config_digest != d.model.config_digest  # learning.signal is in the digest
