"""The Stage way of moving and sensing, as AMRISim (MobileSim's fork) does it, for the emulator's
``mobilesim`` profile (:mod:`cnnav.p3at.profiles`).

- :func:`ramp`: a speed heading for its command at the base's acceleration or deceleration;
- :class:`LaggedCommands`: commands that act a random 0.1-0.2 s after they arrive, in order;
- :class:`StageBase`: the body moved kinematically in the arena's pymunk space: a translation
  step that would bring the body within ``stop_short_m`` of a wall is cut to what is free and
  the speed zeroed (the robot stops that short and stalls while it tries to go on), a rotation
  is never refused, nothing slides (a body that overlaps a wall, after a rotation or a
  SIM_SET_POSE into it, cannot translate: it is stuck until a rotation frees it);
- :func:`ray_ranges`: one ray per sonar from its position along its axis, uniform noise.

Pure functions of state, input and parameters where possible; the classes hold state only.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np
import pymunk

from cnnav.config import SonarSpec
from cnnav.p3at.profiles import Dynamics
from cnnav.robot import world as world_mod

BISECTIONS = 8  # a refused step is cut to its free part within 1/256 of it


def ramp(v: float, target: float, accel: float, decel: float, dt: float) -> float:
    """The speed after ``dt`` [s] of heading from ``v`` for ``target``: at ``accel`` while
    speeding up in the same direction, else at ``decel`` (slowing down, or reversing);
    units [unit/s], [unit/s^2]."""
    if v == target:
        return v
    faster = v * target >= 0 and abs(target) > abs(v)
    step = (accel if faster else decel) * dt
    if abs(target - v) <= step:
        return target
    return v + math.copysign(step, target - v)


class LaggedCommands:
    """Motion commands that act ``lag`` = (shortest, longest) [s] after their arrival (drawn
    uniformly from ``rng``), never before an earlier one. Times are simulated [s]."""

    def __init__(self, lag: tuple[float, float], rng: np.random.Generator):
        self.lag = lag
        self.rng = rng
        self._queue: deque[tuple[float, object]] = deque()
        self._last = -math.inf

    def push(self, t: float, item: object) -> None:
        lo, hi = self.lag
        due = max(self._last, t + (float(self.rng.uniform(lo, hi)) if hi > lo else lo))
        self._last = due
        self._queue.append((due, item))

    def due(self, t: float) -> list[object]:
        """The commands due by ``t`` [s], in order (removed)."""
        out = []
        while self._queue and self._queue[0][0] <= t:
            out.append(self._queue.popleft()[1])
        return out

    def clear(self) -> None:
        self._queue.clear()
        self._last = -math.inf


class StageBase:
    """The robot body of ``world`` moved as Stage moves a position model (module docstring).

    ``v_mm_s`` [mm/s] and ``w_deg_s`` [deg/s] are the base's current speeds; :meth:`step`
    follows the commanded ones for ``dt`` and returns whether a translation was refused.
    """

    def __init__(self, world, body: Sequence[Sequence[float]], dynamics: Dynamics,
                 stop_short_m: float):
        self.world = world
        self.dyn = dynamics
        self.v_mm_s = 0.0
        self.w_deg_s = 0.0
        self._holder = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self._probe = pymunk.Poly(self._holder, [tuple(p) for p in body], radius=stop_short_m)
        self._probe.filter = pymunk.ShapeFilter(categories=world_mod.ROBOT, mask=world_mod.WALLS)

    def stop(self) -> None:
        self.v_mm_s = self.w_deg_s = 0.0

    def blocked(self, x: float, y: float, angle: float) -> bool:
        """Would the body at (``x``, ``y``) [m], ``angle`` [rad] come within the stop-short
        margin of a wall or an obstacle?"""
        self._holder.position = (x, y)
        self._holder.angle = angle
        self._probe.cache_bb()
        return bool(self.world.space.shape_query(self._probe))

    def step(self, v_cmd_mm_s: float, w_cmd_deg_s: float, dt: float) -> bool:
        """One step of ``dt`` [s] toward the commanded speeds (capped at the tops); True if
        the translation was refused (cut short by a wall: the speed is zeroed)."""
        d = self.dyn
        v_cmd = max(-d.top_mm_s, min(d.top_mm_s, v_cmd_mm_s))
        w_cmd = max(-d.top_deg_s, min(d.top_deg_s, w_cmd_deg_s))
        self.v_mm_s = ramp(self.v_mm_s, v_cmd, d.accel_mm_s2, d.decel_mm_s2, dt)
        self.w_deg_s = ramp(self.w_deg_s, w_cmd, d.accel_deg_s2, d.decel_deg_s2, dt)
        body = self.world.body
        x, y = body.position
        angle = body.angle + math.radians(self.w_deg_s) * dt  # a rotation is never refused
        step = self.v_mm_s * dt / 1000.0
        refused = False
        if step:
            c, s = math.cos(angle), math.sin(angle)
            if self.blocked(x + c * step, y + s * step, angle):
                lo, hi = 0.0, 1.0  # the free part of the step
                for _ in range(BISECTIONS):
                    mid = (lo + hi) / 2
                    if self.blocked(x + c * step * mid, y + s * step * mid, angle):
                        hi = mid
                    else:
                        lo = mid
                step *= lo
                self.v_mm_s = 0.0
                refused = True
            x, y = x + c * step, y + s * step
        for b in (body, self.world.control):
            b.position = (x, y)
            b.angle = angle
            b.velocity = (0.0, 0.0)
            b.angular_velocity = 0.0
        self.world.space.reindex_shapes_for_body(body)
        return refused


def ray_ranges(space: pymunk.Space, x: float, y: float, angle: float,
               sonars: Sequence[SonarSpec], range_m: tuple[float, float], noise_mm: float,
               rng: np.random.Generator) -> list[int]:
    """The range [mm] of each sonar: one ray from its position along its axis to the nearest
    wall or obstacle, plus uniform noise of +-``noise_mm``, within ``range_m`` = (min, max)
    [m] (nothing within the maximum reads the maximum). Robot at (``x``, ``y``) [m],
    ``angle`` [rad]."""
    lo, hi = range_m
    c, s = math.cos(angle), math.sin(angle)
    flt = world_mod.wall_filter()
    out = []
    for son in sonars:
        ox = x + (c * son.x_mm - s * son.y_mm) / 1000.0
        oy = y + (s * son.x_mm + c * son.y_mm) / 1000.0
        a = angle + math.radians(son.heading_deg)
        hit = space.segment_query_first((ox, oy), (ox + hi * math.cos(a), oy + hi * math.sin(a)),
                                        0.0, flt)
        if hit is None:
            r_mm = hi * 1000.0
        else:
            r_mm = hit.alpha * hi * 1000.0 + float(rng.uniform(-noise_mm, noise_mm))
        out.append(round(min(max(r_mm, lo * 1000.0), hi * 1000.0)))
    return out
