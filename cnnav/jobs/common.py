"""Pieces shared by the jobs."""

from __future__ import annotations

import os
from pathlib import Path

from cnnav.config import ExperimentConfig


def cores() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def open_log(path: Path, config: ExperimentConfig, arena, extra: dict, sidecar=None):
    """An MCAP recorder for a run, its metadata holding seed, version and ``extra``; written
    by ``sidecar`` (a :class:`cnnav.jobs.sidecar.Sidecar`) if given, else in this process."""
    from cnnav import __version__
    from cnnav.recording.mcap_log import McapRecorder

    if sidecar is not None:
        from cnnav.jobs.sidecar import SidecarLog

        return SidecarLog(sidecar, open_log, path, config, arena, extra)

    meta = {"seed": str(config.seed), "cnnav_version": __version__,
            **{k: str(v) for k, v in extra.items()}}
    return McapRecorder(path, config, arena, meta)
