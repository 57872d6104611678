"""The local workers' fork server's preload (:func:`cnnav.jobs.executor.worker_context`):
imported in that server only, before it forks any worker.

1. The server dies with the process that started it (``PR_SET_PDEATHSIG``): its workers
   hold its "alive" pipe, so it would outlive a SIGKILLed parent as long as they do, and
   they, whose own death signal follows the server, would outlive it too.
2. It imports the tasks' modules and loads the compiled kernels (numba's cache, the RD-CNN's
   ETD matrices), so every worker starts with them; a warm kernel gives the numbers a cold
   one gives.
"""

from __future__ import annotations

import os
import signal
import sys

import numpy as np

import cnnav.jobs.compare  # noqa: F401 - the tasks of compare and sweep
import cnnav.jobs.sweep  # noqa: F401
from cnnav.config import ExperimentConfig
from cnnav.model.rdcnn import settler_for
from cnnav.robot.interface import Action
from cnnav.robot.sim import SimRobot


def die_with_parent() -> None:
    """SIGKILL this process when its parent ends (Linux; elsewhere nothing)."""
    if not sys.platform.startswith("linux"):  # pragma: no cover
        return
    import ctypes

    PR_SET_PDEATHSIG = 1
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() == 1:  # the parent ended before prctl took effect
        os._exit(1)


def warm() -> None:
    """Load the settle kernel (the default parameters) and the sonar kernels: one action of
    the simulator in the bundled default arena."""
    cfg = ExperimentConfig()
    settler_for(cfg.rdcnn).code(np.zeros((4, 4)), np.full((4, 4), 1e-3))
    robot = SimRobot.from_config(cfg)
    robot.reset(rng=np.random.default_rng(0))
    robot.act(Action(0.0, 0.0))
    robot.close()


die_with_parent()
warm()
