import matplotlib

matplotlib.use("Agg")

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

from cnnav.arena import Arena, load_arena  # noqa: E402
from cnnav.config import ExperimentConfig  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def default_config_path() -> Path:
    return REPO / "configs" / "default.yaml"


@pytest.fixture
def config() -> ExperimentConfig:
    """The model defaults in the three-room arena, without sonar noise (exact readings)."""
    return ExperimentConfig(robot={"sonar": {"noise_m": 0.0}})


@pytest.fixture
def three_rooms() -> Arena:
    return load_arena("three_rooms")
