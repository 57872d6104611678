import json

import pytest

from cnnav.errors import ConfigError
from cnnav.modelfile import ModelFile, PatternEntry, SensingState, load_model, save_model


def sample():
    theta = tuple(tuple(0.1 * i for _ in range(10)) for i in range(6))
    return ModelFile(
        config_digest="abc",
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
        (lambda d: d["patterns"][0].update(code=70000), "patterns[0].code: Input should be less than"),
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
