"""The package namespace: the names a script needs, imported lazily."""

import subprocess
import sys

import pytest

import cnnav


def test_imports_in_a_fresh_interpreter_load_only_what_they_need():
    """One interpreter, three steps: ``import cnnav`` loads none of numba, pymunk, pydantic
    or the config; the arena module is plain data (pydantic, no pymunk: its placement checks
    live with the world); a name of the namespace is imported on first use."""
    out = subprocess.run([sys.executable, "-c", (
        "import sys\n"
        "def loaded(): return sorted(m for m in ('numba', 'pymunk', 'pydantic', 'cnnav.config')"
        " if m in sys.modules)\n"
        "import cnnav; print(loaded())\n"
        "import cnnav.arena; print(loaded())\n"
        "from cnnav import SimRobot; print(SimRobot.__module__, 'pymunk' in sys.modules)\n"
    )], capture_output=True, text=True, check=True).stdout.splitlines()
    assert out == ["[]", "['cnnav.config', 'pydantic']", "cnnav.robot.sim True"]


def test_every_exported_name_is_the_defining_modules_object():
    from cnnav.arena import load_arena
    from cnnav.config import ExperimentConfig, load_config
    from cnnav.model.controller import Controller
    from cnnav.model.policies import make_policy
    from cnnav.model.rdcnn import Settler, settle
    from cnnav.modelfile import load_model
    from cnnav.phases import Phase, run_phase
    from cnnav.robot.interface import Action
    from cnnav.robot.sim import SimRobot

    expected = {
        "ExperimentConfig": ExperimentConfig,
        "load_config": load_config,
        "load_arena": load_arena,
        "SimRobot": SimRobot,
        "Controller": Controller,
        "Settler": Settler,
        "settle": settle,
        "load_model": load_model,
        "Phase": Phase,
        "run_phase": run_phase,
        "make_policy": make_policy,
        "Action": Action,
    }
    assert set(cnnav.__all__) == {"__version__", *expected}
    for name, obj in expected.items():
        assert getattr(cnnav, name) is obj
    assert set(cnnav.__all__) <= set(dir(cnnav))
    assert isinstance(cnnav.__version__, str)


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        cnnav.nope  # noqa: B018
