import json

import pytest
import yaml
from pydantic import ValidationError

from cnnav.config import ExperimentConfig, config_schema, load_config
from cnnav.errors import ConfigError


def write(tmp_path, text, name="c.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_default_config_holds_the_papers_values(default_config_path):
    cfg = load_config(default_config_path)
    assert (cfg.rdcnn.mu, cfg.rdcnn.eps, cfg.rdcnn.s, cfg.rdcnn.d1, cfg.rdcnn.d2) == (
        -0.7,
        1.1,
        0.9,
        0.05,
        15.0,
    )
    assert (cfg.reward.h_o, cfg.reward.h_a, cfg.reward.h_p) == (1, 10, 10)
    assert cfg.behaviours.fixed.k_a == 0.35 and cfg.behaviours.forward_m == 0.25
    assert cfg.test.sequences["P1"] == (2, 4, 6, 1, 3, 5)
    assert cfg.learning.max_actions == 15000 and cfg.sensing.m0 == 0.5
    assert cfg.arena == "three_rooms"  # a bundled arena's name is kept as it is


def test_the_shipped_default_config_is_the_model_defaults(default_config_path):
    # every arena of the default config is a bundled name, so nothing needs resolving
    assert load_config(default_config_path) == ExperimentConfig()
    assert ExperimentConfig().robot.sonar.noise_m == 0.03  # the shipped value, not noise-free


def test_every_shipped_config_validates(repo):
    files = sorted((repo / "configs").glob("*.yaml"))
    assert files
    for f in files:
        load_config(f)


def test_config_is_frozen(default_config_path):
    cfg = load_config(default_config_path)
    with pytest.raises(ValidationError):
        cfg.rdcnn.dt = 1.0


def test_unknown_key(tmp_path):
    p = write(tmp_path, "rdcnn:\n  dtt: 0.1\n")
    with pytest.raises(ConfigError) as e:
        load_config(p)
    assert e.value.problems == [f"{p}: rdcnn.dtt: unknown key"]


def test_wrong_type_and_out_of_range_are_all_reported(tmp_path):
    p = write(tmp_path, "seed: -1\nsensing:\n  bins: many\n")
    with pytest.raises(ConfigError) as e:
        load_config(p)
    text = "\n".join(e.value.problems)
    assert len(e.value.problems) == 2
    assert f"{p}: seed: Input should be greater than or equal to 0" in text
    assert f"{p}: sensing.bins:" in text and "integer" in text


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError) as e:
        load_config(tmp_path / "nope.yaml")
    assert "nope.yaml: file not found" in str(e.value)


def test_yaml_syntax_error_names_the_line(tmp_path):
    p = write(tmp_path, "seed: 1\nrdcnn:\n  dt: [0.1\n  mu: 2\n")
    with pytest.raises(ConfigError) as e:
        load_config(p)
    msg = str(e.value)
    assert str(p) in msg and "line 4" in msg and "YAML syntax error" in msg


def test_top_level_must_be_a_mapping(tmp_path):
    with pytest.raises(ConfigError, match="mapping"):
        load_config(write(tmp_path, "- 1\n- 2\n"))


def test_overrides(default_config_path):
    cfg = load_config(default_config_path, ["rdcnn.dt=0.05", "seed=7", "behaviours.fixed.k_o=0.1"])
    assert cfg.rdcnn.dt == 0.05 and cfg.seed == 7 and cfg.behaviours.fixed.k_o == 0.1
    with pytest.raises(ConfigError) as e:
        load_config(default_config_path, ["rdcnn.nope=1"])
    assert e.value.problems == ["--set: rdcnn.nope: unknown key"]
    with pytest.raises(ConfigError, match="--set: rdcnn.dt: Input should be greater than 0"):
        load_config(default_config_path, ["rdcnn.dt=-1"])
    with pytest.raises(ConfigError, match="KEY.PATH=VALUE"):
        load_config(default_config_path, ["rdcnn.dt"])
    with pytest.raises(ConfigError, match="is a value, not a section"):
        load_config(default_config_path, ["seed.x=1"])


def test_euler_with_a_large_step_is_rejected(default_config_path):
    with pytest.raises(ConfigError, match="Euler diverges"):
        load_config(default_config_path, ["rdcnn.integrator=euler", "rdcnn.dt=0.02"])


def test_show_roundtrips(default_config_path):
    cfg = load_config(default_config_path)
    again = ExperimentConfig.model_validate(yaml.safe_load(cfg.to_yaml()))
    assert again == cfg and again.digest() == cfg.digest()
    assert load_config(default_config_path, ["seed=1"]).digest() != cfg.digest()


def test_schema_describes_units():
    schema = config_schema()
    json.dumps(schema)
    dt = schema["$defs"]["RDCNNConfig"]["properties"]["dt"]
    assert "time units" in dt["description"] and dt["exclusiveMinimum"] == 0


def test_arenas_are_bundled_names_or_paths_relative_to_the_config(tmp_path, monkeypatch):
    sub = tmp_path / "exp"
    sub.mkdir()
    p = write(sub, "arena: rooms/mine.yaml\ntest:\n  second_arena: three_rooms\n")
    monkeypatch.chdir(tmp_path)
    cfg = load_config(p)
    assert cfg.arena == str(sub / "rooms" / "mine.yaml")  # against the config file, not the cwd
    assert cfg.test.second_arena == "three_rooms" and cfg.test.moving_arena == "moving_target"
    absolute = load_config(p, [f"arena={tmp_path / 'a.yml'}"])
    assert absolute.arena == str(tmp_path / "a.yml")
    assert ExperimentConfig().arena == "three_rooms"


def test_list_items_are_named_with_brackets_in_files_and_overrides(tmp_path, default_config_path):
    p = write(tmp_path, "test:\n  headings_deg: [0, north]\n")
    with pytest.raises(ConfigError) as e:
        load_config(p)
    assert e.value.problems == [
        f"{p}: test.headings_deg[1]: Input should be a valid number, unable to parse string as a "
        "number (got 'north')"
    ]
    with pytest.raises(ConfigError) as e:
        load_config(default_config_path, ["test.headings_deg=[0, 90, north]"])
    assert e.value.problems[0].startswith("--set: test.headings_deg[2]: Input should be a valid")
    with pytest.raises(ConfigError) as e:  # a validator's message, without pydantic's prefix
        load_config(default_config_path, ["rdcnn.integrator=euler", "rdcnn.dt=0.02"])
    assert e.value.problems == [
        f"{default_config_path}: rdcnn: dt: forward Euler diverges for dt > 0.01 "
        "(stiffest eigenvalue ~ -104)"
    ]


def test_yaml_on_libyaml_reads_and_writes_what_pyyamls_python_does(repo):
    """yaml_load / yaml_dump (libyaml's parser and emitter where PyYAML has them) give the
    values and the text of yaml.safe_load / safe_dump, on every shipped YAML file, the
    resolved default config, and --set values that YAML 1.1 resolves by form."""
    from cnnav.config import _DUMPER, _LOADER, yaml_dump, yaml_load

    assert _LOADER is yaml.CSafeLoader and _DUMPER is yaml.CSafeDumper  # the wheel has libyaml
    files = sorted({*repo.glob("configs/**/*.yaml"), *repo.glob("cnnav/**/*.yaml")})
    assert len(files) >= 6
    for f in files:
        text = f.read_text()
        data = yaml_load(text)
        assert data == yaml.safe_load(text), f
        assert yaml_dump(data) == yaml.safe_dump(data, sort_keys=False), f
    resolved = ExperimentConfig().model_dump(mode="json")
    assert ExperimentConfig().to_yaml() == yaml.safe_dump(resolved, sort_keys=False)
    for raw in ("1e3", "1.0e3", "0x1f", "on", "null", "~", "[1, 2.5]", "{a: b}", "2026-12-14",
                ".inf", "0.1", "-0", "'x'"):
        assert yaml_load(raw) == yaml.safe_load(raw), raw
    for bad in ("seed: 1\nrdcnn:\n  dt: [0.1\n  mu: 2\n", "a: @x\n", "a:\n  - 1\n - 2\n"):
        errors = []
        for load in (yaml_load, yaml.safe_load):
            with pytest.raises(yaml.YAMLError) as e:
                load(bad)
            errors.append(str(e.value))
        assert errors[0] == errors[1]  # the Python parser's message: "found character '@' ..."
