"""Sonar rays against the arena's static shapes, compiled: Chipmunk's segment queries
(``cpShapeSegmentQuery`` of segments, circles and polygons, with query radius 0) written out
in numba, operation for operation, so that a ray's hit fraction is the one
``cpSpaceSegmentQueryFirst`` returns, bit for bit (tests/robot/test_sim_fastpath.py compares
them on random poses in every bundled arena).

Division follows IEEE 754 (numba's ``error_model="numpy"``), as in C: a degenerate segment
(both ends at one point) gives Chipmunk's NaN arithmetic, not a ZeroDivisionError.

Why: the ring's 40 rays per reading cost ~50 us through pymunk's cffi binding (one call per
ray plus the Python around it), a third of a simulated action; here one call casts them all.
The arena's static shapes are few (tens), so every ray is tested against every shape; the
bounding-box tree Chipmunk walks only skips shapes that cannot be nearer.

Geometry (:class:`StaticGeometry`, read from a pymunk space's static shapes, units m):
``segs`` (n, 7) rows ``ax, ay, bx, by, nx, ny, r`` (end points, unit normal, radius);
``circles`` (n, 3) rows ``cx, cy, r``; polygon vertices ``poly_v`` (m, 2), their edge normals
``poly_n`` (m, 2) (Chipmunk's plane ``i``: vertex ``i`` and the normal of the edge from vertex
``i - 1``), radii ``poly_r`` (p,) and the first vertex of each polygon ``poly_start`` (p + 1,);
``bounds`` (n + n_circles + p, 3) a circle ``cx, cy, R`` around each shape (segments, circles,
polygons in that order), with which a sonar skips the shapes outside its beam.
"""

from __future__ import annotations

import math
import sys
from typing import NamedTuple

import numba as nb
import numpy as np
import pymunk

DBL_MIN = sys.float_info.min  # Chipmunk's CPFLOAT_MIN


class StaticGeometry(NamedTuple):
    segs: np.ndarray
    circles: np.ndarray
    poly_v: np.ndarray
    poly_n: np.ndarray
    poly_r: np.ndarray
    poly_start: np.ndarray
    bounds: np.ndarray


def _normalize(x: float, y: float) -> tuple[float, float]:
    """Chipmunk's ``cpvnormalize``: ``v * (1 / (|v| + DBL_MIN))``."""
    k = 1.0 / (math.sqrt(x * x + y * y) + DBL_MIN)
    return x * k, y * k


def static_geometry(space: pymunk.Space, shape_filter: pymunk.ShapeFilter) -> StaticGeometry | None:
    """The shapes a query with ``shape_filter`` sees, if all are static shapes on the static
    body (an identity transform: their local coordinates are their world ones) and of the three
    kinds; None otherwise (the caller then queries through pymunk)."""
    segs, circles, verts, normals, radii, starts = [], [], [], [], [], [0]
    for shape in space.shapes:
        if shape.filter.rejects_collision(shape_filter) or shape.sensor:
            continue
        if shape.body is not space.static_body:
            return None
        if isinstance(shape, pymunk.Segment):
            n = shape.normal
            segs.append((shape.a.x, shape.a.y, shape.b.x, shape.b.y, n.x, n.y, shape.radius))
        elif isinstance(shape, pymunk.Circle):
            circles.append((shape.offset.x, shape.offset.y, shape.radius))
        elif isinstance(shape, pymunk.Poly):
            v = [(p.x, p.y) for p in shape.get_vertices()]
            for i, (x, y) in enumerate(v):
                px, py = v[i - 1]
                dx, dy = x - px, y - py
                normals.append(_normalize(dy, -dx))  # cpvrperp(v_i - v_(i-1))
                verts.append((x, y))
            radii.append(shape.radius)
            starts.append(len(verts))
        else:  # pragma: no cover - no other static shapes are built
            return None
    as2 = lambda rows, k: np.asarray(rows, dtype=np.float64).reshape(-1, k)  # noqa: E731
    bounds = [((ax + bx) / 2, (ay + by) / 2, math.hypot(bx - ax, by - ay) / 2 + r)
              for ax, ay, bx, by, _, _, r in segs]
    bounds += circles
    for p, r in enumerate(radii):
        v = np.asarray(verts[starts[p]:starts[p + 1]])
        c = v.mean(axis=0)
        bounds.append((c[0], c[1], float(np.hypot(*(v - c).T).max()) + r))
    return StaticGeometry(as2(segs, 7), as2(circles, 3), as2(verts, 2), as2(normals, 2),
                          np.asarray(radii, dtype=np.float64),
                          np.asarray(starts, dtype=np.int64), as2(bounds, 3))


@nb.njit(cache=True, inline="always", error_model="numpy")
def _circle_alpha(cx, cy, r, ax, ay, bx, by):
    """CircleSegmentQuery (radius 0): the hit fraction of a -> b on the circle, 1.0 if none."""
    dax, day = ax - cx, ay - cy
    dbx, dby = bx - cx, by - cy
    aa = dax * dax + day * day
    ab = dax * dbx + day * dby
    qa = aa - 2.0 * ab + (dbx * dbx + dby * dby)
    qb = ab - aa
    det = qb * qb - qa * (aa - r * r)
    if det >= 0.0:
        t = (-qb - math.sqrt(det)) / qa
        if 0.0 <= t and t <= 1.0:
            return t
    return 1.0


@nb.njit(cache=True, inline="always", error_model="numpy")
def _closest_dist(px, py, ax, ay, bx, by):
    """|p - closest point of segment a-b| (cpClosetPointOnSegment, then cpvlength)."""
    dx, dy = ax - bx, ay - by
    t = (dx * (px - bx) + dy * (py - by)) / (dx * dx + dy * dy)
    t = t if t < 1.0 else 1.0  # cpfclamp01: cpfmax(0, cpfmin(t, 1))
    t = 0.0 if 0.0 > t else t
    qx, qy = px - (bx + dx * t), py - (by + dy * t)
    return math.sqrt(qx * qx + qy * qy)


@nb.njit(cache=True, inline="always", error_model="numpy")
def inside(ax, ay, segs, circles, poly_v, poly_n, poly_r, poly_start):
    """Whether the point a [m] lies within (or on) a static shape: the point query with which
    ``cpShapeSegmentQuery`` starts (a segment from there hits at fraction 0)."""
    for i in range(segs.shape[0]):
        if _closest_dist(ax, ay, segs[i, 0], segs[i, 1], segs[i, 2], segs[i, 3]) \
                - segs[i, 6] <= 0.0:
            return True
    for i in range(circles.shape[0]):
        qx, qy = ax - circles[i, 0], ay - circles[i, 1]
        if math.sqrt(qx * qx + qy * qy) - circles[i, 2] <= 0.0:
            return True
    for p in range(poly_r.shape[0]):
        lo, hi = poly_start[p], poly_start[p + 1]
        # cpPolyShapePointQuery: signed distance to the outline, less the radius
        outside = False
        min_dist = math.inf
        v0x, v0y = poly_v[hi - 1, 0], poly_v[hi - 1, 1]
        for i in range(lo, hi):
            v1x, v1y = poly_v[i, 0], poly_v[i, 1]
            outside = outside or (poly_n[i, 0] * (ax - v1x) + poly_n[i, 1] * (ay - v1y) > 0.0)
            dist = _closest_dist(ax, ay, v0x, v0y, v1x, v1y)
            if dist < min_dist:
                min_dist = dist
            v0x, v0y = v1x, v1y
        if (min_dist if outside else -min_dist) - poly_r[p] <= 0.0:
            return True
    return False


@nb.njit(cache=True, inline="always", error_model="numpy")
def ray_hit(ax, ay, bx, by, segs, circles, poly_v, poly_n, poly_r, poly_start, keep):
    """The smallest hit fraction of a -> b [m] on the outlines of the static shapes with
    ``keep`` True (in the order of ``bounds``; 1.0: none), for a start outside every shape
    (see :func:`inside`)."""
    best = 1.0
    n_segs, n_circles = segs.shape[0], circles.shape[0]
    for i in range(n_segs):
        if not keep[i]:
            continue
        sax, say, sbx, sby = segs[i, 0], segs[i, 1], segs[i, 2], segs[i, 3]
        nx, ny, r = segs[i, 4], segs[i, 5], segs[i, 6]
        d = (sax - ax) * nx + (say - ay) * ny
        fx, fy = (-nx, -ny) if d > 0.0 else (nx, ny)
        ox, oy = fx * r - ax, fy * r - ay
        qax, qay = sax + ox, say + oy
        qbx, qby = sbx + ox, sby + oy
        ddx, ddy = bx - ax, by - ay
        alpha = 1.0
        if (ddx * qay - ddy * qax) * (ddx * qby - ddy * qbx) <= 0.0:
            d_off = d + (-r if d > 0.0 else r)
            ad = -d_off
            bd = (ddx * nx + ddy * ny) - d_off
            if ad * bd < 0.0:
                alpha = ad / (ad - bd)
        elif r != 0.0:
            a1 = _circle_alpha(sax, say, r, ax, ay, bx, by)
            a2 = _circle_alpha(sbx, sby, r, ax, ay, bx, by)
            alpha = a1 if a1 < a2 else a2
        if alpha < best:
            best = alpha
    for i in range(n_circles):
        if not keep[n_segs + i]:
            continue
        alpha = _circle_alpha(circles[i, 0], circles[i, 1], circles[i, 2], ax, ay, bx, by)
        if alpha < best:
            best = alpha
    for p in range(poly_r.shape[0]):
        if not keep[n_segs + n_circles + p]:
            continue
        lo, hi, r = poly_start[p], poly_start[p + 1], poly_r[p]
        count = hi - lo
        alpha = 1.0
        hit = False
        for i in range(lo, hi):
            nx, ny = poly_n[i, 0], poly_n[i, 1]
            an = ax * nx + ay * ny
            d = an - (poly_v[i, 0] * nx + poly_v[i, 1] * ny) - r
            if d < 0.0:
                continue
            bn = bx * nx + by * ny
            den = an - bn
            t = d / (den if den > DBL_MIN else DBL_MIN)
            if t < 0.0 or 1.0 < t:
                continue
            px = ax * (1.0 - t) + bx * t
            py = ay * (1.0 - t) + by * t
            dt = nx * py - ny * px
            j = lo + (i - lo - 1 + count) % count
            dt_min = nx * poly_v[j, 1] - ny * poly_v[j, 0]
            dt_max = nx * poly_v[i, 1] - ny * poly_v[i, 0]
            if dt_min <= dt and dt <= dt_max:
                alpha = t  # the last edge that matches, as Chipmunk's loop keeps
                hit = True
        if r > 0.0:  # the bevelled vertices
            for i in range(lo, hi):
                ac = _circle_alpha(poly_v[i, 0], poly_v[i, 1], r, ax, ay, bx, by)
                if ac < alpha:
                    alpha = ac
                    hit = True
        if hit and alpha < best:
            best = alpha
    return best


@nb.njit(cache=True, error_model="numpy")
def first_hit(ax, ay, bx, by, segs, circles, poly_v, poly_n, poly_r, poly_start, bounds):
    """The fraction along a -> b [m] of the first static shape hit (1.0: none, 0.0: a inside
    one): ``cpSpaceSegmentQueryFirst`` with radius 0 over the geometry."""
    if inside(ax, ay, segs, circles, poly_v, poly_n, poly_r, poly_start):
        return 0.0
    keep = np.ones(bounds.shape[0], dtype=np.bool_)
    return ray_hit(ax, ay, bx, by, segs, circles, poly_v, poly_n, poly_r, poly_start, keep)


#: how far [m] the beam test widens the shapes' circles beyond rounding errors
_CULL_MARGIN_M = 1e-6


@nb.njit(cache=True, inline="always", error_model="numpy")
def _in_beam(ox, oy, a_min, a_max, length, bounds, keep):
    """``keep[j]``: shape ``j``'s circle meets the beam from (ox, oy) [m] between the world
    directions ``a_min`` and ``a_max`` [rad] (less than pi apart), ``length`` [m] long. A
    superset: inside both edges' half-planes widened by R, within length + R of the origin."""
    nlx, nly = -math.sin(a_max), math.cos(a_max)  # outward normal of the left edge
    nrx, nry = math.sin(a_min), -math.cos(a_min)  # ... of the right edge
    for j in range(bounds.shape[0]):
        cx, cy = bounds[j, 0] - ox, bounds[j, 1] - oy
        r = bounds[j, 2] + _CULL_MARGIN_M
        reach = length + r
        keep[j] = (cx * nlx + cy * nly <= r and cx * nrx + cy * nry <= r
                   and cx * cx + cy * cy <= reach * reach)


@nb.njit(cache=True, inline="always", error_model="numpy")
def ring_nearest(x, y, theta, sonar_xy, sonar_rays, angles, length, segs, circles, poly_v,
                 poly_n, poly_r, poly_start, bounds, out):
    """Per sonar, the smallest hit fraction of its rays (1.0: no echo within ``length``) into
    ``out``, for a robot at ``(x, y)`` [m] heading ``theta`` [rad]: sonar ``i`` sits at
    ``sonar_xy[i]`` [m, body frame] and casts ``sonar_rays[i]`` consecutive rays of
    ``angles`` [rad, body frame], ``length`` [m] long. The arithmetic of
    :meth:`cnnav.robot.sonar.RingCaster.nearest`'s pymunk path, in its order."""
    c, s = math.cos(theta), math.sin(theta)
    keep = np.empty(bounds.shape[0], dtype=np.bool_)
    k = 0
    for i in range(sonar_xy.shape[0]):
        ox, oy = sonar_xy[i, 0], sonar_xy[i, 1]
        sx = x + c * ox - s * oy
        sy = y + s * ox + c * oy
        n = sonar_rays[i]
        if inside(sx, sy, segs, circles, poly_v, poly_n, poly_r, poly_start):
            out[i] = 0.0  # every ray starts in a shape: first_hit 0 (one test for the sonar)
            k += n
            continue
        lo, hi = angles[k], angles[k]
        for j in range(k + 1, k + n):
            lo, hi = min(lo, angles[j]), max(hi, angles[j])
        _in_beam(sx, sy, lo + theta - 1e-9, hi + theta + 1e-9, length, bounds, keep)
        best = 1.0
        for _ in range(n):
            a = angles[k] + theta
            f = ray_hit(sx, sy, sx + length * math.cos(a), sy + length * math.sin(a),
                        segs, circles, poly_v, poly_n, poly_r, poly_start, keep)
            if f < best:
                best = f
            k += 1
        out[i] = best


@nb.njit(cache=True, error_model="numpy")
def ring_ranges(x, y, theta, sonar_xy, sonar_rays, angles, min_m, max_m, noise, segs,
                circles, poly_v, poly_n, poly_r, poly_start, bounds, out):
    """The ring's ranges [m] into ``out``: :func:`ring_nearest` (rays ``max_m`` long) clipped
    to [min_m, max_m], plus ``noise[i]`` [m] on the sonars with an echo, clipped again
    (``noise`` empty: none). The numbers of ``RingCaster.ranges`` then ``add_noise``."""
    ring_nearest(x, y, theta, sonar_xy, sonar_rays, angles, max_m, segs, circles, poly_v,
                 poly_n, poly_r, poly_start, bounds, out)
    noisy = noise.shape[0] > 0
    for i in range(out.shape[0]):
        f = out[i]
        r = f * max_m
        r = min_m if min_m > r else r  # Python's min(max(r, lo), hi)
        r = max_m if max_m < r else r
        if noisy and f < 1.0:
            r = r + noise[i]
            r = min_m if min_m > r else r
            r = max_m if max_m < r else r
        out[i] = r
