import json

import pytest
from typer.testing import CliRunner

from cnnav.cli import app
from cnnav.config import load_config
from cnnav.errors import CnnavError, ConfigError
from cnnav.jobs.test import EpisodeResult, build_test_spec, latest_model, run_episode, run_test
from cnnav.modelfile import ModelFile, SensingState, save_model

runner = CliRunner()


def cfg(default_config_path, tmp_path, *sets):
    return load_config(default_config_path, [f"output_dir={tmp_path}", *sets])


def spec(c, **kw):
    args = {
        "policy": "fixed",
        "sequence": None,
        "model": None,
        "arena_path": None,
        "heading": None,
        "scenario": "sequence",
    } | kw
    return build_test_spec(c, **args)


def test_sequences_are_resolved(default_config_path, tmp_path):
    c = cfg(default_config_path, tmp_path)
    assert spec(c).sequence == (1, 2, 3, 4, 5, 6) and spec(c).sequence_name == "P0"
    assert spec(c, sequence="P3").sequence == (3, 5, 2, 4, 6, 1)
    assert spec(c, sequence="2,4").sequence == (2, 4)
    s2 = spec(c, arena_path=c.test.second_arena)
    assert s2.sequence_name == "arena" and s2.sequence == (1, 2, 3)
    with pytest.raises(ConfigError, match="targets \\[9\\]"):
        spec(c, sequence="1,9")
    with pytest.raises(ConfigError, match="not a sequence name"):
        spec(c, sequence="P9")
    with pytest.raises(ConfigError, match="--policy"):
        spec(c, policy="greedy")


def test_learned_without_a_model_says_what_to_do(default_config_path, tmp_path):
    c = cfg(default_config_path, tmp_path)
    with pytest.raises(CnnavError, match="run `cnnav learn` first"):
        spec(c, policy="learned")


def test_unfinished_run_is_reported_as_such(default_config_path, tmp_path, no_figures):
    c = cfg(default_config_path, tmp_path, "test.max_actions=7")
    r, traj = run_episode(c, spec(c))
    assert r.actions == 7 and not r.finished and r.stop_reason == "max_actions"
    assert len(traj.codes) == 7 and len(traj.path) == 8
    assert r.to_json()["finished"] is False and r.to_json()["actions"] == 7
    res = runner.invoke(
        app,
        [
            "test",
            "--policy",
            "fixed",
            "-c",
            str(default_config_path),
            "--set",
            "test.max_actions=7",
            "--no-log",
            "--out",
            str(tmp_path / "cli"),
        ],
    )
    assert res.exit_code == 0 and "UNFINISHED (max_actions)" in res.stdout
    saved = json.loads((tmp_path / "cli" / "result.json").read_text())
    assert saved["finished"] is False and saved["actions"] == 7


def test_a_test_run_writes_its_result_and_every_figure(default_config_path, tmp_path):
    c = cfg(default_config_path, tmp_path, "test.moving_max_actions=12")
    s = spec(c, scenario="moving-target")
    path, r = run_test(c, s, tmp_path / "mv", log=False)
    saved = json.loads((path / "result.json").read_text())
    assert list(saved) == [*r.to_json(), "pattern_runs"]
    assert EpisodeResult.from_json(saved) == r
    assert sum(run["length"] for run in saved["pattern_runs"]) == r.actions == 12
    assert saved["caught"] is False and saved["caught_at"] is None
    for png in ("trajectory.png", "patterns.png", "distance.png"):
        assert (path / png).read_bytes()[:4] == b"\x89PNG"
    assert not (path / "log.mcap").exists()


def test_same_seed_same_episode(default_config_path, tmp_path):
    c = cfg(default_config_path, tmp_path, "test.max_actions=150")
    a, ta = run_episode(c, spec(c, policy="random"))
    b, tb = run_episode(c, spec(c, policy="random"))
    assert a.without_timing() == b.without_timing()
    assert ta.pattern_runs() == tb.pattern_runs() and ta.path == tb.path
    c2 = cfg(default_config_path, tmp_path, "test.max_actions=150", "seed=1")
    _, td = run_episode(c2, spec(c2, policy="random"))
    assert td.pattern_runs() != ta.pattern_runs()


def test_heading_changes_the_start(default_config_path, tmp_path):
    c = cfg(default_config_path, tmp_path, "test.max_actions=3")
    a, ta = run_episode(c, spec(c, heading=0.0))
    b, tb = run_episode(c, spec(c, heading=180.0))
    assert a.spec.heading_deg == 0.0 and a.path_length_m > 0
    assert ta.pattern_runs() != tb.pattern_runs() or a.path_length_m != b.path_length_m


def test_moving_target_scenario(default_config_path, tmp_path):
    c = cfg(default_config_path, tmp_path)
    s = spec(c, scenario="moving-target")
    assert s.max_actions == c.test.moving_max_actions
    r, _ = run_episode(c, s)
    assert r.spec.scenario == "moving-target" and "caught" in r.to_json()
    assert r.caught == r.finished
    if r.caught:
        assert r.caught_at == r.actions
    with pytest.raises(ConfigError, match="moving"):
        spec(c, scenario="moving-target", arena_path=c.arena)


# --------------------------------------------------------------------------- the model to test
def fake_learn_run(path, config, status="complete", bins=10):
    """A learn run directory as `cnnav learn` leaves it: config, model (of ``config``), manifest."""
    path.mkdir(parents=True)
    (path / "config.yaml").write_text(config.to_yaml())
    save_model(
        ModelFile(
            config_digest=config.model_digest(), sensing=SensingState(theta=[[0.0] * bins] * 6)
        ),
        path / "model.json",
    )
    (path / "manifest.json").write_text(json.dumps({"command": "learn", "status": status}))
    return path


def test_latest_model_is_the_newest_complete_learn_run(default_config_path, tmp_path):
    c = cfg(default_config_path, tmp_path)
    done = fake_learn_run(tmp_path / "20250101-000000-learn", c)
    fake_learn_run(tmp_path / "20250102-000000-learn", c, status="interrupted")
    fake_learn_run(tmp_path / "20250103-000000-learn", c, status="failed")
    fake_learn_run(tmp_path / "20250104-000000-learn", c, status="running")
    (tmp_path / "20250105-000000-learn").mkdir()
    (tmp_path / "20250105-000000-learn" / "model.json").write_text("{}")  # no manifest
    assert latest_model(c) == done / "model.json"
    assert spec(c, policy="learned").model == str(done / "model.json")
    (done / "manifest.json").write_text(json.dumps({"command": "learn", "status": "interrupted"}))
    with pytest.raises(CnnavError, match="no complete learn run under"):
        latest_model(c)


def test_a_model_of_another_config_is_a_user_error(default_config_path, tmp_path, no_figures):
    run = fake_learn_run(tmp_path / "learned", cfg(default_config_path, tmp_path))
    common = [
        "test",
        "--policy",
        "learned",
        "--model",
        str(run),
        "-c",
        str(default_config_path),
        "--no-log",
        "--set",
        f"output_dir={tmp_path}",
    ]
    res = runner.invoke(
        app,
        [*common, "--set", "rdcnn.dt=0.1", "--set", "sensing.m0=0.4", "--out", str(tmp_path / "a")],
    )
    assert res.exit_code == 2 and isinstance(res.exception, SystemExit)
    assert res.stderr == (
        f"error: {run / 'model.json'}: learned with a different config "
        "(sections rdcnn, sensing differ from this config); rerun with "
        f"--config {run / 'config.yaml'}\n"
    )
    assert not (tmp_path / "a").exists()
    res = runner.invoke(app, [*common, "--set", "sensing.bins=12", "--out", str(tmp_path / "b")])
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert res.stderr.startswith(
        f"error: {run / 'model.json'}: sensing.theta: the model has 10 SN bins, this "
        "config 12 (sensing.bins); learned with a different config")
    assert len(res.stderr.splitlines()) == 1
    res = runner.invoke(
        app,
        [
            *common,
            "--set",
            "seed=9",
            "--set",
            "test.max_actions=3",
            "--set",
            "robot.sonar.noise_m=0",
            "--out",
            str(tmp_path / "c"),
        ],
    )
    assert res.exit_code == 0, res.output  # seed, phases and robot are not the model's


def test_arena_option_takes_a_bundled_name_from_any_directory(
    default_config_path, tmp_path, monkeypatch, no_figures
):
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(
        app,
        [
            "test",
            "--policy",
            "fixed",
            "--arena",
            "second_arena",
            "-c",
            str(default_config_path),
            "--set",
            "test.max_actions=7",
            "--no-log",
            "--out",
            "run",
        ],
    )
    assert res.exit_code == 0, res.output
    saved = json.loads((tmp_path / "run" / "result.json").read_text())
    assert saved["arena"] == "second_arena" and saved["arena_name"] == "second arena"
    assert saved["sequence_name"] == "arena" and saved["sequence"] == [1, 2, 3]
