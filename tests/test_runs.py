import json

import pytest

from cnnav.config import ExperimentConfig
from cnnav.errors import CnnavError
from cnnav.runs import Run, atomic_write_text, fresh_run_dir


def test_fresh_run_dirs_never_collide(tmp_path):
    a = fresh_run_dir(tmp_path, "basins")
    b = fresh_run_dir(tmp_path, "basins")
    assert a != b and a.is_dir() and b.is_dir()
    assert a.name.endswith("-basins")


def test_out_must_be_new_or_empty(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert fresh_run_dir(tmp_path, "x", empty) == empty
    full = tmp_path / "full"
    full.mkdir()
    (full / "result.json").write_text("keep me")
    with pytest.raises(CnnavError, match="not empty"):
        fresh_run_dir(tmp_path, "x", full)
    assert (full / "result.json").read_text() == "keep me"


def test_run_writes_config_and_manifest(tmp_path):
    cfg = ExperimentConfig(output_dir=str(tmp_path), seed=11)
    with Run.create(cfg, "demo", grid=3) as run:
        m = json.loads((run.path / "manifest.json").read_text())
        assert m["status"] == "running" and m["ended"] is None
    m = json.loads((run.path / "manifest.json").read_text())
    assert m["status"] == "complete" and m["seed"] == 11 and m["grid"] == 3
    assert m["command"] == "demo" and m["cnnav_version"] and m["ended"]
    assert "seed: 11" in (run.path / "config.yaml").read_text()


def test_interrupted_run_is_marked(tmp_path):
    cfg = ExperimentConfig(output_dir=str(tmp_path))
    with pytest.raises(KeyboardInterrupt):
        with Run.create(cfg, "demo") as run:
            raise KeyboardInterrupt
    assert json.loads((run.path / "manifest.json").read_text())["status"] == "interrupted"


def test_atomic_write_leaves_no_temporaries(tmp_path):
    p = tmp_path / "a.txt"
    atomic_write_text(p, "one")
    atomic_write_text(p, "two")
    assert p.read_text() == "two"
    assert [f.name for f in tmp_path.iterdir()] == ["a.txt"]
