import json

import numpy as np
import pytest

from cnnav.config import load_config
from cnnav.jobs.learn import run_learn
from cnnav.modelfile import load_model


def cfg(default_config_path, tmp_path, *sets):
    return load_config(default_config_path, [f"output_dir={tmp_path}", *sets])


def test_same_seed_gives_identical_model(default_config_path, tmp_path):
    c = cfg(default_config_path, tmp_path, "learning.max_actions=300", "seed=4")
    a, _ = run_learn(c, tmp_path / "a", log=False)
    b, _ = run_learn(c, tmp_path / "b", log=False)
    assert (a / "model.json").read_bytes() == (b / "model.json").read_bytes()
    assert (a / "curves.csv").read_bytes() == (b / "curves.csv").read_bytes()
    c2 = cfg(default_config_path, tmp_path, "learning.max_actions=300", "seed=5")
    d, _ = run_learn(c2, tmp_path / "d", log=False)
    assert (a / "model.json").read_bytes() != (d / "model.json").read_bytes()


def test_learning_improves_on_its_own_start(default_config_path, tmp_path):
    c = cfg(default_config_path, tmp_path, "learning.max_actions=4000", "seed=0")
    _, s = run_learn(c, tmp_path / "run", log=False)
    first, last = s["per_1000_actions"][0], s["per_1000_actions"][-1]
    assert last["collisions"] < 0.85 * first["collisions"]
    assert last["mean_rf"] > first["mean_rf"]


def test_stop_rules(default_config_path, tmp_path):
    c = cfg(default_config_path, tmp_path, "learning.stop_targets=1")
    _, s = run_learn(c, tmp_path / "t", log=False)
    assert s["stop_reason"] == "targets" and s["targets_found"] == 1
    c = cfg(default_config_path, tmp_path, "learning.stop_sigma=0.9", "learning.stop_window=20")
    _, s = run_learn(c, tmp_path / "s", log=False)
    assert s["stop_reason"] == "sigma" and s["actions"] < 15000
    c = cfg(default_config_path, tmp_path, "learning.max_actions=50")
    _, s = run_learn(c, tmp_path / "m", log=False)
    assert s["stop_reason"] == "max_actions" and s["actions"] == 50


def test_ctrl_c_saves_what_is_done(default_config_path, tmp_path):
    c = cfg(default_config_path, tmp_path, "learning.max_actions=5000")

    def interrupt(rec, result):
        if rec.step == 199:
            raise KeyboardInterrupt

    path, s = run_learn(c, tmp_path / "run", progress=interrupt, log=False)
    assert s["stop_reason"] == "interrupted" and s["actions"] == 200
    assert json.loads((path / "manifest.json").read_text())["status"] == "interrupted"
    model = load_model(path / "model.json")
    assert sum(p.count for p in model.patterns) == 200
    assert (path / "weights.png").exists() and (path / "state.json").exists()


def test_resume_continues_the_run(default_config_path, tmp_path):
    c = cfg(default_config_path, tmp_path, "learning.max_actions=300")
    first, s1 = run_learn(c, tmp_path / "one", log=False)
    second, s2 = run_learn(None, tmp_path / "two", resume=first,
                           resume_overrides=["learning.max_actions=500"], log=False)
    assert s2["actions"] == 200 and s2["total_actions"] == 500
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
        run_learn(None, tmp_path / "four", resume=first, log=False,
                  resume_overrides=["learning.max_actions=500", "learning.eps=0.2"])
    assert e.value.problems == [
        f"{first / 'model.json'}: learned with a different config (section learning differs "
        "from this config); --resume continues with the run's own config.yaml: --set must "
        "leave these sections as they are"]
    assert not (tmp_path / "four").exists()
    with pytest.raises(ConfigError, match="max_actions"):
        run_learn(None, tmp_path / "three", resume=second, log=False)
    assert np.isfinite(s2["wall_s"])


def _counts(info):
    return {c["topic"]: c["messages"] for c in info["channels"]}


def test_learn_log_holds_every_action_also_after_ctrl_c(default_config_path, tmp_path):
    from cnnav.recording.inspect import log_info

    c = cfg(default_config_path, tmp_path, "learning.max_actions=120")
    path, s = run_learn(c, tmp_path / "full")
    info = log_info(path / "log.mcap")
    assert info["complete"] and _counts(info)["/metrics"] == 120
    # log times are simulated time: the last message is at the run's simulated end
    assert 0 < info["end_s"] < 1000

    def interrupt(rec, result):
        if rec.step == 49:
            raise KeyboardInterrupt

    c = cfg(default_config_path, tmp_path, "learning.max_actions=5000")
    path, s = run_learn(c, tmp_path / "cut", progress=interrupt)
    info = log_info(path / "log.mcap")
    assert s["stop_reason"] == "interrupted"
    assert info["complete"] and _counts(info)["/metrics"] == 50
