"""cnnav: Turing-pattern perception (RD-CNN) and motor-map learning for robot navigation.

The names a script needs, importable from the package::

    from cnnav import Controller, SimRobot, load_config, run_phase

    config = load_config("configs/default.yaml")
    with SimRobot.from_config(config) as robot:
        ...

They are imported on first use (PEP 562), so ``import cnnav`` stays cheap for the command
line: numba and pymunk are loaded only when a name that needs them is used.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

#: public name -> the module that defines it
_EXPORTS = {
    "ExperimentConfig": "cnnav.config",
    "load_config": "cnnav.config",
    "load_arena": "cnnav.arena",
    "SimRobot": "cnnav.robot.sim",
    "Controller": "cnnav.model.controller",
    "Settler": "cnnav.model.rdcnn",
    "settle": "cnnav.model.rdcnn",
    "load_model": "cnnav.modelfile",
    "Phase": "cnnav.phases",
    "run_phase": "cnnav.phases",
    "make_policy": "cnnav.model.policies",
    "Action": "cnnav.robot.interface",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'cnnav' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
