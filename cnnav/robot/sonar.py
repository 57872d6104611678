"""The front sonar ring: beam geometry and ranges as pure functions, ray casting through pymunk.

Each sonar of ``robot.sonar.ring`` sits at ``(x_mm, y_mm)`` in the body frame (x forward, y to
the left) and looks along ``heading_deg``. Its beam, ``beam_deg`` wide, is sampled by ``rays``
rays spread evenly across it (one ray: the axis); the sonar reports the nearest hit. Ranges are
measured from the transducer and clipped to [min_m, max_m]; no echo within max_m reads max_m
(SPEC §2, §8). Optional Gaussian noise (``noise_m``) is added to echoes only.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from cnnav.config import SonarConfig
from cnnav.robot import raycast


def beam_layout(sonar: SonarConfig) -> tuple[np.ndarray, np.ndarray]:
    """Ray origins and angles in the body frame, ``rays`` consecutive rays per sonar.

    Returns ``origins`` (n_sonars * rays, 2) [m] and ``angles`` (n_sonars * rays,) [rad, CCW
    from the body's x axis].
    """
    if sonar.rays == 1:
        offsets = np.zeros(1)
    else:
        offsets = np.linspace(-sonar.beam_deg / 2, sonar.beam_deg / 2, sonar.rays)
    origins, angles = [], []
    for s in sonar.ring:
        for off in offsets:
            origins.append((s.x_mm / 1000.0, s.y_mm / 1000.0))
            angles.append(math.radians(s.heading_deg + off))
    return np.asarray(origins, dtype=float), np.asarray(angles, dtype=float)


def ray_segments(
    x: float, y: float, theta_rad: float, origins: np.ndarray, angles: np.ndarray, length_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """World start and end points (M, 2) [m] of the body-frame rays for a robot at (x, y, theta).

    ``origins`` (M, 2) [m] and ``angles`` (M,) [rad] are body-frame (see :func:`beam_layout`);
    each ray is ``length_m`` [m] long.
    """
    c, s = math.cos(theta_rad), math.sin(theta_rad)
    starts = np.empty_like(origins)
    starts[:, 0] = x + c * origins[:, 0] - s * origins[:, 1]
    starts[:, 1] = y + s * origins[:, 0] + c * origins[:, 1]
    a = angles + theta_rad
    ends = np.empty_like(origins)
    ends[:, 0] = starts[:, 0] + length_m * np.cos(a)
    ends[:, 1] = starts[:, 1] + length_m * np.sin(a)
    return starts, ends


def sonar_ranges(
    fractions: np.ndarray, rays: int, min_m: float, max_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Ranges [m] of each sonar from the hit fractions of its rays.

    ``fractions`` (n_sonars * rays,) is where along each ray (of length ``max_m``) the first hit
    lies, 1.0 for no hit. Returns ``ranges`` (n_sonars,) clipped to [min_m, max_m] [m] and
    ``echo`` (n_sonars,) True where some ray hit within ``max_m``.
    """
    nearest = np.asarray(fractions, dtype=float).reshape(-1, rays).min(axis=1)
    return np.clip(nearest * max_m, min_m, max_m), nearest < 1.0


def add_noise(
    ranges: np.ndarray, echo: np.ndarray, sonar: SonarConfig, rng: np.random.Generator
) -> np.ndarray:
    """Ranges with N(0, noise_m^2) added to the echoes, clipped to [min_m, max_m] [m].

    Draws one normal variate per sonar from ``rng`` whenever ``noise_m > 0`` (none otherwise),
    so the stream of draws does not depend on what the sonars see.
    """
    if sonar.noise_m <= 0:
        return ranges
    noisy = ranges + np.where(echo, rng.normal(0.0, sonar.noise_m, ranges.shape), 0.0)
    return np.clip(noisy, sonar.min_m, sonar.max_m)


def pair_ranges(
    ranges: np.ndarray | tuple[float, ...], sonar: SonarConfig
) -> tuple[float, float, float]:
    """(d_left, d_front, d_right) [m]: the minimum of each configured sonar pair."""
    r = ranges
    return (
        float(min([r[i] for i in sonar.left])),
        float(min([r[i] for i in sonar.front])),
        float(min([r[i] for i in sonar.right])),
    )


def cast_rays(
    space: pymunk.Space, starts: np.ndarray, ends: np.ndarray, shape_filter: pymunk.ShapeFilter
) -> np.ndarray:
    """Fraction (M,) along each segment ``starts[i] -> ends[i]`` of the first shape hit, 1.0 if
    none; only shapes passing ``shape_filter`` are seen (the robot's own body is not)."""
    query = space.segment_query_first
    out = []
    for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
        hit = query(a, b, 0.0, shape_filter)
        out.append(1.0 if hit is None else hit.alpha)
    return np.asarray(out)


class RingCaster:
    """The ring's ranges at a pose, the fast way: the same numbers as :func:`ray_segments`,
    :func:`cast_rays` and :func:`sonar_ranges` (bit for bit; tests/robot/test_sim_fastpath.py
    checks it on random poses in every bundled arena), with the beam geometry cached. A space
    whose walls are all static segments, circles and polygons (every arena's) is read once
    into arrays and every ray of a reading cast in one compiled call (:mod:`cnnav.robot.raycast`,
    Chipmunk's segment queries written out; :meth:`read` adds the noise there too); any other
    space goes through Chipmunk's ``cpSpaceSegmentQueryFirst``, called directly, and without
    pymunk's cffi binding through those functions.

    ``origins``, ``angles``: :func:`beam_layout`; ``rays`` per sonar; ``max_m`` ray length and
    ``min_m`` [m]; ``shape_filter``: what the rays see.
    """

    def __init__(self, origins: np.ndarray, angles: np.ndarray, rays: int, min_m: float,
                 max_m: float, shape_filter: pymunk.ShapeFilter):
        self.origins, self.angles = origins, angles
        self.rays, self.min_m, self.max_m = rays, min_m, max_m
        self.shape_filter = shape_filter
        # (x, y, rays) of each sonar: its rays share the transducer's origin
        ox, oy = origins[:, 0].tolist(), origins[:, 1].tolist()
        self._sonars = []
        for i in range(0, len(ox), rays):
            same = all(ox[j] == ox[i] and oy[j] == oy[i] for j in range(i, i + rays))
            if same:
                self._sonars.append((ox[i], oy[i], rays))
            else:  # pragma: no cover - a layout whose rays start apart: one ray at a time
                self._sonars.extend((ox[j], oy[j], 1) for j in range(i, i + rays))
        self._sonar_xy = np.array([(sx, sy) for sx, sy, _ in self._sonars], dtype=np.float64)
        self._sonar_rays = np.array([n for _, _, n in self._sonars], dtype=np.int64)
        self._out = np.empty(len(self._sonars))
        self._no_noise = np.empty(0)
        self._space: pymunk.Space | None = None
        self._geometry: raycast.StaticGeometry | None = None
        try:
            from pymunk._chipmunk import ffi, lib
        except ImportError:  # pragma: no cover - another pymunk layout
            self._lib = None
            return
        self._lib = lib
        self._flt = ffi.new("cpShapeFilter *", tuple(shape_filter))
        self._info = ffi.new("cpSegmentQueryInfo *")

    def _geometry_of(self, space: pymunk.Space) -> raycast.StaticGeometry | None:
        if space is not self._space:  # a new world: read its static shapes once
            self._space = space
            self._geometry = raycast.static_geometry(space, self.shape_filter)
        return self._geometry

    def read(self, space: pymunk.Space, x: float, y: float, theta_rad: float,
             sonar: SonarConfig, rng: np.random.Generator | None) -> list[float]:
        """The ring's noisy ranges [m] at the pose: :meth:`ranges` then :meth:`add_noise` (the
        same draws and numbers), in one compiled call where the space allows."""
        geometry = self._geometry_of(space)
        if geometry is None:
            return self.add_noise(*self.ranges(space, x, y, theta_rad), sonar, rng)
        noise = (rng.normal(0.0, sonar.noise_m, (len(self._sonars),)) if sonar.noise_m > 0
                 else self._no_noise)
        out = self._out
        raycast.ring_ranges(x, y, theta_rad, self._sonar_xy, self._sonar_rays, self.angles,
                            self.min_m, self.max_m, noise, *geometry, out)
        return out.tolist()

    def nearest(self, space: pymunk.Space, x: float, y: float, theta_rad: float) -> list[float]:
        """Per sonar, the smallest hit fraction of its rays (1.0: no echo within max_m)."""
        if self._geometry_of(space) is not None:  # every ray in one compiled call
            out = self._out
            raycast.ring_nearest(x, y, theta_rad, self._sonar_xy, self._sonar_rays,
                                 self.angles, self.max_m, *self._geometry, out)
            return out.tolist()
        lib = self._lib
        if lib is None or not hasattr(space, "_space"):  # pragma: no cover
            starts, ends = ray_segments(x, y, theta_rad, self.origins, self.angles, self.max_m)
            f = cast_rays(space, starts, ends, self.shape_filter)
            return f.reshape(-1, self.rays).min(axis=1).tolist()
        return self._nearest_cp(space, x, y, theta_rad)

    def _nearest_cp(self, space: pymunk.Space, x: float, y: float,
                    theta_rad: float) -> list[float]:
        """:meth:`nearest` through Chipmunk's ``cpSpaceSegmentQueryFirst``, one ray at a time
        (a space with shapes :func:`raycast.static_geometry` does not cover)."""
        lib = self._lib
        c, s = math.cos(theta_rad), math.sin(theta_rad)
        a = self.angles + theta_rad
        length = self.max_m
        dx = (length * np.cos(a)).tolist()
        dy = (length * np.sin(a)).tolist()
        query, cp_space, flt, info = lib.cpSpaceSegmentQueryFirst, space._space, self._flt[0], \
            self._info
        out = []
        first = 0
        for ox, oy, n in self._sonars:
            sx = x + c * ox - s * oy
            sy = y + s * ox + c * oy
            best = 1.0
            for k in range(first, first + n):
                # a NULL shape pointer is false: no hit
                if query(cp_space, (sx, sy), (sx + dx[k], sy + dy[k]), 0.0, flt, info) \
                        and info.alpha < best:
                    best = info.alpha
            first += n
            out.append(best)
        return out

    def ranges(self, space: pymunk.Space, x: float, y: float,
               theta_rad: float) -> tuple[list[float], list[bool]]:
        """:func:`sonar_ranges` at the pose: ranges [m] clipped to [min_m, max_m] and echoes."""
        near = self.nearest(space, x, y, theta_rad)
        lo, hi = self.min_m, self.max_m
        return [min(max(f * hi, lo), hi) for f in near], [f < 1.0 for f in near]

    @staticmethod
    def add_noise(ranges: list[float], echo: list[bool], sonar: SonarConfig,
                  rng: np.random.Generator) -> list[float]:
        """:func:`add_noise` on plain lists: the same draws and the same numbers."""
        if sonar.noise_m <= 0:
            return ranges
        noise = rng.normal(0.0, sonar.noise_m, (len(ranges),)).tolist()
        lo, hi = sonar.min_m, sonar.max_m
        return [min(max(r + (n if e else 0.0), lo), hi)
                for r, n, e in zip(ranges, noise, echo, strict=True)]
