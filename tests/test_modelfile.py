import json

import pytest

from cnnav.config import ExperimentConfig
from cnnav.errors import ConfigError
from cnnav.modelfile import (
    ModelFile,
    PatternEntry,
    SensingState,
    check_model,
    load_model,
    save_model,
)


def sample():
    theta = tuple(tuple(0.1 * i for _ in range(10)) for i in range(6))
    return ModelFile(
        config_digest={"rdcnn": "abc"},
        sensing=SensingState(theta=theta, m=0.3),
        patterns=(PatternEntry(code=52274, k=(0.2, 0.3, 0.5), sigma=0.5, count=4),),
    )


def test_roundtrip_file_and_run_dir(tmp_path):
    m = sample()
    save_model(m, tmp_path / "model.json")
    assert load_model(tmp_path / "model.json") == m
    assert load_model(tmp_path) == m  # a run directory means its model.json


@pytest.mark.parametrize(
    "edit, expect",
    [
        (lambda d: d.update(version=99), "version: unsupported model version 99"),
        (lambda d: d.update(format="x"), "not a cnnav model file"),
        (lambda d: d["sensing"].update(theta=[[0.0] * 10] * 5), "sensing.theta"),
        (
            lambda d: d["patterns"][0].update(code=70000),
            "patterns[0].code: Input should be less than",
        ),
        (lambda d: d.update(extra=1), "extra: unknown key"),
    ],
)
def test_bad_model_files(tmp_path, edit, expect):
    data = json.loads(sample().model_dump_json())
    edit(data)
    p = tmp_path / "model.json"
    p.write_text(json.dumps(data))
    with pytest.raises(ConfigError) as e:
        load_model(p)
    assert str(p) in str(e.value) and expect in str(e.value)


def test_not_json_names_the_line(tmp_path):
    p = tmp_path / "m.json"
    p.write_text('{\n  "format": \n}')
    with pytest.raises(ConfigError, match="line 3"):
        load_model(p)
    with pytest.raises(ConfigError, match="not found"):
        load_model(tmp_path / "none.json")


# --------------------------------------------------------------------------- model vs config
def learned_with(config, bins=10):
    return ModelFile(
        config_digest=config.model_digest(), sensing=SensingState(theta=[[0.0] * bins] * 6)
    )


def test_a_model_fits_its_config_whatever_the_seed_paths_robot_and_stop_rules(tmp_path):
    p = tmp_path / "model.json"
    save_model(learned_with(ExperimentConfig()), p)
    other = ExperimentConfig(
        seed=5,
        output_dir="elsewhere",
        arena="/abs/arena.yaml",
        robot={"sonar": {"noise_m": 0.0}},
        test={"max_actions": 3},
        learning={"max_actions": 20000, "stop_sigma": 0.01},
    )
    assert load_model(p, other) == learned_with(ExperimentConfig())


def test_a_model_of_another_config_names_the_file_the_sections_and_the_run_config(tmp_path):
    p = tmp_path / "model.json"
    save_model(learned_with(ExperimentConfig()), p)
    (tmp_path / "config.yaml").write_text(ExperimentConfig().to_yaml())
    two = ExperimentConfig(rdcnn={"dt": 0.1}, sensing={"aging": 0.99})
    with pytest.raises(ConfigError) as e:
        load_model(p, two)
    assert e.value.problems == [
        f"{p}: learned with a different config (sections rdcnn, sensing differ from this "
        f"config); rerun with --config {tmp_path / 'config.yaml'}"
    ]
    for section in ({"learning": {"eps": 0.2}}, {"behaviours": {"forward_m": 0.3}}):
        with pytest.raises(ConfigError, match=f"section {next(iter(section))} differs"):
            load_model(p, ExperimentConfig(**section))


def test_check_model_without_a_run_config_and_with_a_hint(tmp_path):
    p = tmp_path / "m.json"
    model = learned_with(ExperimentConfig())
    with pytest.raises(ConfigError) as e:
        check_model(model, ExperimentConfig(learning={"lam": 0.9}), p)
    assert e.value.problems == [
        f"{p}: learned with a different config (section learning differs from this config)"
    ]
    with pytest.raises(ConfigError, match=r"differs from this config\); do this$"):
        check_model(model, ExperimentConfig(learning={"lam": 0.9}), p, hint="do this")


def test_sn_bins_that_do_not_fit_the_config_are_a_load_error(tmp_path):
    p = tmp_path / "model.json"
    save_model(ModelFile(sensing=SensingState(theta=[[0.0] * 12] * 6)), p)  # no digest
    assert load_model(p).sensing.theta[0] == (0.0,) * 12  # readable without a config
    with pytest.raises(ConfigError) as e:
        load_model(p, ExperimentConfig())
    assert e.value.problems == [
        f"{p}: sensing.theta: the model has 12 SN bins, this config 10 (sensing.bins)"
    ]
    load_model(p, ExperimentConfig(sensing={"bins": 12}))


def test_a_version_1_model_is_refused(tmp_path):
    data = json.loads(sample().model_dump_json()) | {"version": 1, "config_digest": "0" * 64}
    p = tmp_path / "model.json"
    p.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match="unsupported model version 1 \\(this cnnav reads 2\\)"):
        load_model(p)


def test_learning_writes_the_digest_of_its_config():
    import numpy as np

    from cnnav.model.controller import Controller
    from cnnav.model.policies import LearnedPolicy

    config = ExperimentConfig(seed=3)
    model = Controller(config, np.random.default_rng(0), LearnedPolicy(), learning=True).model()
    assert model.config_digest == ExperimentConfig().model_digest()
    assert set(model.config_digest) == {"rdcnn", "sensing", "learning", "behaviours"}
