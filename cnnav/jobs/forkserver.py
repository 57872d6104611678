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

import cnnav.jobs.compare  # noqa: F401 - the tasks of compare and sweep
import cnnav.jobs.sweep  # noqa: F401
from cnnav.jobs.executor import die_with_parent, warm_kernels

die_with_parent()
warm_kernels()
