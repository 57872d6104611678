"""What ``cnnav learn --resume RUN`` checks of a learn run's ``state.json`` before it creates
anything: its schema (:class:`StateFile`: counts not negative, a pose of three finite numbers,
a numpy PCG64 generator state, a sigma window of finite numbers with its sum, a last reading
of the robot's form) and its fit with the run's config and arena (:func:`check_state`: the
pose inside the bounds and clear of the walls as the simulator places it, the active target
one of the arena's, the reading's sonars the ring's). Every problem is one line naming the
file and the key, e.g. ``RUN/state.json: pose: the robot's body overlaps walls[0]``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from cnnav.arena import Arena
from cnnav.config import ExperimentConfig
from cnnav.errors import ConfigError, Invalid, located, validate_model
from cnnav.userfiles import read_json

STATE_FORMAT = "cnnav-learn-state"


class _Plain(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class PoseState(_Plain):
    x: float = Field(description="[m]")
    y: float = Field(description="[m]")
    theta_deg: float = Field(description="[deg]")


class ReadingState(_Plain):
    """A :class:`cnnav.robot.interface.Reading` as ``dataclasses.asdict`` writes it."""

    d_front: float = Field(ge=0)
    d_left: float = Field(ge=0)
    d_right: float = Field(ge=0)
    sonar: tuple[float, ...] = Field(min_length=1)
    target_detected: bool
    target_phase_deg: float | None
    target_distance_m: float | None = Field(ge=0)
    pose: PoseState
    target_bearing_deg: float | None
    target_xy: tuple[float, float] | None
    active_target: int | None = Field(ge=0)
    collided: bool
    new_contact: bool
    targets_found: tuple[int, ...]
    done: bool
    turned_deg: float = 0.0
    moved_m: float = 0.0
    time_s: float = 0.0
    bumpers: int = Field(0, ge=0, lt=1 << 16,
                         description="the stall/bumper bits of the SIP (robot/bumpers.py)")


class StateFile(_Plain):
    """The schema of ``state.json`` (:meth:`cnnav.jobs.learn.LearnState.to_json`)."""

    format: Literal["cnnav-learn-state"]
    version: Literal[1]
    step: int = Field(ge=0, description="actions done [count]")
    targets_found: int = Field(ge=0)
    collisions: int = Field(ge=0)
    contact_actions: int = Field(0, ge=0)
    pose: PoseState
    active_target: int | None = Field(ge=0)
    rng: dict = Field(description="numpy's PCG64 bit generator state")
    prev_rotation_deg: float = 0.0
    prev_reflex: bool = False
    active_target_xy: tuple[float, float] | None = None
    sigma_window: tuple[float, ...] | None = None
    sigma_sum: float | None = None
    reading: ReadingState | None = None
    model_sha256: str | None = None

    @model_validator(mode="after")
    def _window(self) -> StateFile:
        if (self.sigma_window is None) != (self.sigma_sum is None):
            raise ValueError("sigma_window and sigma_sum go together (the window of the "
                             "sigma stop rule and its sum)")
        if self.sigma_window is not None and any(s < 0 for s in self.sigma_window):
            raise ValueError("sigma_window: a sigma is negative")
        return self


def rng_problem(state) -> str | None:
    """Why ``state`` is not a numpy PCG64 generator state (None if it is one)."""
    try:
        np.random.default_rng(0).bit_generator.state = state
    except (ValueError, KeyError, TypeError, OverflowError) as exc:
        return f"not a numpy PCG64 generator state ({type(exc).__name__}: {exc})"
    return None


def read_state(path: Path) -> dict:
    """The content of a state file (a regular file, JSON, of :class:`StateFile`'s form, its
    ``rng`` a PCG64 state); ConfigError with every problem, one line each, otherwise."""
    state = read_json(path)
    if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
        raise ConfigError(located(path, "format", "not a cnnav learn state"))
    try:
        validate_model(StateFile, state)
    except Invalid as exc:
        raise ConfigError(*exc.located(path)) from None
    if why := rng_problem(state["rng"]):
        raise ConfigError(located(path, "rng", why))
    return state


def check_state(state, config: ExperimentConfig, arena: Arena, source: Path) -> None:
    """Raise ConfigError unless the :class:`~cnnav.jobs.learn.LearnState` ``state`` fits
    ``config`` and ``arena``: its pose where the simulator can place the robot (inside the
    bounds, the body overlapping no wall by more than the simulator's reset tolerance), its
    active target one of the arena's (learning.targets: places), its reading's sonars as
    many as the config's ring."""
    from cnnav.robot.placement import pose_problem
    from cnnav.robot.sim import SimRobot

    problems = []
    p = state.pose
    if why := pose_problem(arena, config.robot.body, p, SimRobot.reset_tolerance_m):
        problems.append(("pose", why))
    ids = [t.id for t in arena.targets]
    if (config.learning.targets == "places" and state.active_target is not None
            and state.active_target not in ids):
        problems.append(("active_target", f"{state.active_target} is not a target of the "
                         f"arena {arena.name!r} (it has {ids})"))
    ring = len(config.robot.sonar.ring)
    if state.reading is not None and len(state.reading.sonar) != ring:
        problems.append(("reading.sonar", f"{len(state.reading.sonar)} ranges, the config's "
                         f"ring has {ring} sonars"))
    if problems:
        raise ConfigError(*(located(source, key, msg) for key, msg in problems))
