import pytest

from cnnav.arena import load_arena
from cnnav.bench.mcap import synthetic_records
from cnnav.config import ExperimentConfig
from cnnav.recording.mcap_log import McapRecorder


@pytest.fixture
def config() -> ExperimentConfig:
    return ExperimentConfig(seed=7)


@pytest.fixture
def arena():
    return load_arena("three_rooms")


@pytest.fixture
def write_log(tmp_path, config, arena):
    """write_log(n, name=..., **recorder_kwargs) -> (path, records): a complete log of n actions."""

    def write(n: int, name: str = "log.mcap", records=None, **kwargs):
        recs = records if records is not None else synthetic_records(config, arena, n, seed=3)
        path = tmp_path / name
        with McapRecorder(path, config, arena, {"phase": "learn", "run": "t1"}, **kwargs) as rec:
            for r in recs:
                rec.record(r)
        return path, recs

    return write
