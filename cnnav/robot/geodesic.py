"""The geodesic distance to a target through an arena's free space: the ground truth of the
task reward (:func:`cnnav.model.reward.task_reward`).

The free space is a grid of ``GRID_M`` cells over the arena's bounds whose clearance (the
exact distance from the cell's centre to the nearest wall surface or obstacle, walls as the
capsules the simulator builds) is at least ``passage_m`` (default
:data:`cnnav.generator.PASSAGE_M`, the P3-AT's half width and 5 cm: where the robot's centre
can pass). The distance field of a target is computed once, the first time it is asked for
(Dijkstra's algorithm, :func:`scipy.sparse.csgraph.dijkstra`, from the target's cell over the
free cells' 16-neighbour graph: the 8 neighbours and the 8 knight moves, each only between
free cells and past free cells, so its lengths are within 2.7 % of the Euclidean length of
the shortest path; 8 neighbours alone would be 8 %). A point's distance is the bilinear
interpolation of the four cell centres around it when all four are free; otherwise that of
the nearest free cell plus the straight way to it (a robot pressed against a wall has its
centre in a cell of less clearance).
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np

from cnnav.arena import Arena
from cnnav.generator import PASSAGE_M, polygon_distance, segment_distance
from cnnav.robot.interface import Reading

#: the grid's cell [m]
GRID_M = 0.05
#: the target is joined to the free cells within this many cells of it by straight edges
SEED_CELLS = 3
#: distance fields kept per arena (a learning run with random targets meets a new one per find)
CACHE = 32
#: the 16 neighbour moves (di, dj), each with the cells it passes that must be free too: an
#: orthogonal move none, a diagonal the two cells beside it, a knight move (1, 2) the two
#: cells (0, 1) and (1, 1) its segment crosses
_MOVES = ([((0, 1), ()), ((1, 0), ()), ((0, -1), ()), ((-1, 0), ())]
          + [((si, sj), ((si, 0), (0, sj))) for si in (1, -1) for sj in (1, -1)]
          + [((si, 2 * sj), ((0, sj), (si, sj))) for si in (1, -1) for sj in (1, -1)]
          + [((2 * si, sj), ((si, 0), (si, sj))) for si in (1, -1) for sj in (1, -1)])


def arena_clearance(arena: Arena, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """The exact distance [m] from each point to the nearest wall surface or obstacle
    (negative inside one), walls as the simulator's capsules."""
    d = np.full(np.shape(px), np.inf)
    for a, b, r in arena.wall_capsules():
        d = np.minimum(d, segment_distance(px, py, a, b) - r)
    for ob in arena.obstacles:
        if ob.type == "circle":
            d = np.minimum(d, np.hypot(px - ob.x, py - ob.y) - ob.r)
        else:
            pts = ob.corners() if ob.type == "box" else list(ob.points)
            d = np.minimum(d, polygon_distance(px, py, pts))
    return d


class GeodesicField:
    """Geodesic distances [m] to targets in ``arena`` (see the module docstring).

    :meth:`distance` (x, y) to a target at ``target_xy``; :meth:`progress_m`: how much an
    action brought the robot nearer the target that was active when it began (what the task
    reward pays)."""

    def __init__(self, arena: Arena, passage_m: float = PASSAGE_M, grid_m: float = GRID_M):
        from scipy import ndimage, sparse

        b = arena.bounds
        self.grid_m = grid_m
        self.x0, self.y0 = b.xmin + grid_m / 2, b.ymin + grid_m / 2
        xs = np.arange(self.x0, b.xmax, grid_m)
        ys = np.arange(self.y0, b.ymax, grid_m)
        X, Y = np.meshgrid(xs, ys)  # rows: y, columns: x
        self.free = arena_clearance(arena, X, Y) >= passage_m
        ny, nx = self.free.shape
        self.shape = (ny, nx)
        # for every cell, the nearest free cell (itself if free)
        _, idx = ndimage.distance_transform_edt(~self.free, return_indices=True)
        self._near_i, self._near_j = idx[0], idx[1]
        rows, cols, lengths = [], [], []
        ii, jj = np.nonzero(self.free)
        for (di, dj), via in _MOVES:
            i2, j2 = ii + di, jj + dj
            ok = (i2 >= 0) & (i2 < ny) & (j2 >= 0) & (j2 < nx)
            ok[ok] &= self.free[i2[ok], j2[ok]]
            for vi, vj in via:
                i3, j3 = ii + vi, jj + vj
                ok[ok] &= self.free[i3[ok], j3[ok]]
            rows.append(ii[ok] * nx + jj[ok])
            cols.append(i2[ok] * nx + j2[ok])
            lengths.append(np.full(int(ok.sum()), math.hypot(di, dj) * grid_m))
        n = ny * nx  # and one more node: the target, joined to the free cells near it
        self._graph = sparse.csr_matrix(
            (np.concatenate(lengths), (np.concatenate(rows), np.concatenate(cols))),
            shape=(n + 1, n + 1))
        self._fields: OrderedDict[tuple[float, float], np.ndarray] = OrderedDict()

    def _cell(self, x: float, y: float) -> tuple[int, int]:
        ny, nx = self.shape
        j = min(max(int(round((x - self.x0) / self.grid_m)), 0), nx - 1)
        i = min(max(int(round((y - self.y0) / self.grid_m)), 0), ny - 1)
        return i, j

    def _centre(self, i: int, j: int) -> tuple[float, float]:
        return self.x0 + j * self.grid_m, self.y0 + i * self.grid_m

    def field(self, target_xy: tuple[float, float]) -> np.ndarray:
        """The distance field [m] of the target at ``target_xy`` (rows y, columns x; inf
        where not free or not connected to the target), computed once per target."""
        key = (float(target_xy[0]), float(target_xy[1]))
        f = self._fields.get(key)
        if f is not None:
            self._fields.move_to_end(key)
            return f
        from scipy import sparse
        from scipy.sparse.csgraph import dijkstra

        # the target's node: an edge of the exact straight length to every free cell within
        # SEED_CELLS cells of it (or, if none, to the nearest free cell)
        ny, nx = self.shape
        n = ny * nx
        i, j = self._cell(*key)
        r = SEED_CELLS
        ii, jj = np.mgrid[max(i - r, 0):min(i + r + 1, ny), max(j - r, 0):min(j + r + 1, nx)]
        ii, jj = ii.ravel(), jj.ravel()
        keep = self.free[ii, jj]
        if not keep.any():
            ii, jj = np.array([self._near_i[i, j]]), np.array([self._near_j[i, j]])
        else:
            ii, jj = ii[keep], jj[keep]
        cx, cy = self.x0 + jj * self.grid_m, self.y0 + ii * self.grid_m
        seed = sparse.csr_matrix((np.hypot(cx - key[0], cy - key[1]),
                                  (np.full(len(ii), n), ii * nx + jj)), shape=(n + 1, n + 1))
        d = dijkstra(self._graph + seed, directed=True, indices=n)
        f = d[:n].reshape(self.shape)
        self._fields[key] = f
        if len(self._fields) > CACHE:
            self._fields.popitem(last=False)
        return f

    def distance(self, x: float, y: float, target_xy: tuple[float, float]) -> float:
        """The geodesic distance [m] from (x, y) to the target at ``target_xy`` (inf: no way
        there through the free space)."""
        f = self.field(target_xy)
        ny, nx = self.shape
        u, v = (x - self.x0) / self.grid_m, (y - self.y0) / self.grid_m
        j0, i0 = math.floor(u), math.floor(v)
        if 0 <= i0 < ny - 1 and 0 <= j0 < nx - 1:
            quad = f[i0:i0 + 2, j0:j0 + 2]
            if np.all(np.isfinite(quad)):
                fu, fv = u - j0, v - i0
                return float(quad[0, 0] * (1 - fu) * (1 - fv) + quad[0, 1] * fu * (1 - fv)
                             + quad[1, 0] * (1 - fu) * fv + quad[1, 1] * fu * fv)
        i, j = self._cell(x, y)
        i, j = int(self._near_i[i, j]), int(self._near_j[i, j])
        cx, cy = self._centre(i, j)
        return float(f[i, j] + math.hypot(x - cx, y - cy))

    def progress_m(self, before: Reading, after: Reading) -> float:
        """The decrease [m] of the geodesic distance to the target active at ``before`` from
        the robot's true pose in ``before`` to its true pose in ``after`` (0 with no active
        target, or none reachable)."""
        if before.target_xy is None:
            return 0.0
        d0 = self.distance(before.pose.x, before.pose.y, before.target_xy)
        d1 = self.distance(after.pose.x, after.pose.y, before.target_xy)
        if not (math.isfinite(d0) and math.isfinite(d1)):
            return 0.0
        return d0 - d1
