"""Seeded arenas at the paper's scale (``cnnav arena generate``): the distribution that Table 4's
generalisation claim is tested over (``cnnav generalise``, docs/generalisation.md).

One seed gives one arena, through one ``numpy.random.Generator``:

* a rectangle of sides ~ U(5, 9) m (the paper's arenas: 7.5 x 4.5 m, §4.1; its second arena
  is not published);
* a kind: ``rooms`` (1-3 partitions, each a wall across the hall with one or two doorways of
  at least ``DOOR_MIN_M`` = 1 m, or a wall from one side with a gap of at least that at its
  end, as the shipped second arena's), ``clutter`` (pillars and crates in an open hall) or
  ``mixed`` (both); drawn from the seed unless given;
* 3-6 targets (radius 0.4 m, as the shipped arenas'), at least ``TARGET_CLEARANCE_M`` = 0.5 m
  from every wall and obstacle and 1 m apart; a start pose with the robot's body clear of
  everything; the target sequence in id order.

Every arena is checked before it is returned: the robot's body can reach each target from the
start, computed on a grid (``GRID_M``) of the free space whose clearance (the exact distance
to the nearest wall or obstacle) is at least the robot's half width plus a margin
(:data:`PASSAGE_M`), its connected components labelled by ``scipy.ndimage.label``; a target
counts as reached when a free cell lies within its radius. The arena then passes the same
validation as an arena file (:func:`cnnav.robot.placement.check_placement`). A draw that fails
is drawn again, at most ``tries`` times (then an error says so).

Families (:data:`FAMILIES`): ``validation`` seeds 1000-1019, for any choice; ``test`` seeds
2000-2049, reported once.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cnnav.arena import Arena, arena_problems, parse_arena
from cnnav.config import P3AT_BODY, yaml_dump
from cnnav.errors import CnnavError

KINDS = ("rooms", "clutter", "mixed")
#: the generated families: seeds and what they are for
FAMILIES = {"validation": range(1000, 1020), "test": range(2000, 2050)}

SIDE_M = (5.0, 9.0)  # hall sides [m]
WALL_M = 0.1  # wall thickness [m]
DOOR_MIN_M, DOOR_MAX_M = 1.0, 1.6  # doorway widths [m]
TARGET_RADIUS_M = 0.4
TARGET_CLEARANCE_M = 0.5  # targets from every wall and obstacle [m]
TARGET_SPACING_M = 1.0  # targets from each other and from the start [m]
GRID_M = 0.05  # the reachability grid's cell [m]
#: the clearance a passage needs: the P3-AT's half width (0.2525 m) and 5 cm of margin [m]
PASSAGE_M = 0.3
TRIES = 200


@dataclass(frozen=True)
class Layout:
    """A drawn layout before it is an arena: walls as polylines (x, y lists), obstacles as
    arena-file mappings, targets, the start."""

    width: float
    height: float
    walls: list[list[tuple[float, float]]]
    obstacles: list[dict]
    targets: list[tuple[float, float]]
    start: tuple[float, float, float]


# --------------------------------------------------------------------------- geometry
def segment_distance(px: np.ndarray, py: np.ndarray, a, b) -> np.ndarray:
    """Distance [m] from the points (px, py) to the segment a-b."""
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    n = dx * dx + dy * dy
    t = np.clip(((px - ax) * dx + (py - ay) * dy) / n, 0.0, 1.0) if n > 0 else 0.0
    return np.hypot(px - (ax + t * dx), py - (ay + t * dy))


def polygon_distance(px: np.ndarray, py: np.ndarray, points) -> np.ndarray:
    """Signed distance [m] from the points to a convex polygon (negative inside)."""
    pts = list(points)
    d = np.min([segment_distance(px, py, pts[i], pts[(i + 1) % len(pts)])
                for i in range(len(pts))], axis=0)
    inside = np.ones(px.shape, dtype=bool)
    area = sum(pts[i][0] * pts[(i + 1) % len(pts)][1] - pts[(i + 1) % len(pts)][0] * pts[i][1]
               for i in range(len(pts)))
    sign = 1.0 if area > 0 else -1.0
    for i in range(len(pts)):
        (ax, ay), (bx, by) = pts[i], pts[(i + 1) % len(pts)]
        inside &= sign * ((bx - ax) * (py - ay) - (by - ay) * (px - ax)) >= 0
    return np.where(inside, -d, d)


def box_corners(ob: dict) -> list[tuple[float, float]]:
    c, s = math.cos(math.radians(ob["angle_deg"])), math.sin(math.radians(ob["angle_deg"]))
    hw, hh = ob["w"] / 2, ob["h"] / 2
    return [(ob["x"] + c * x - s * y, ob["y"] + s * x + c * y)
            for x, y in ((-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh))]


def clearance(px: np.ndarray, py: np.ndarray, layout: Layout) -> np.ndarray:
    """The exact distance [m] from each point to the nearest wall surface or obstacle
    (negative inside one)."""
    d = np.full(np.shape(px), np.inf)
    for line in layout.walls:
        for a, b in zip(line[:-1], line[1:], strict=True):
            d = np.minimum(d, segment_distance(px, py, a, b) - WALL_M / 2)
    for ob in layout.obstacles:
        if ob["type"] == "circle":
            d = np.minimum(d, np.hypot(px - ob["x"], py - ob["y"]) - ob["r"])
        else:
            d = np.minimum(d, polygon_distance(px, py, box_corners(ob)))
    return d


def free_space(layout: Layout, passage_m: float = PASSAGE_M):
    """The reachability grid: cell centres (X, Y) [m], the clearance there [m], and the
    labels of the connected free space (clearance >= ``passage_m``; 0: not free)."""
    from scipy import ndimage

    xs = np.arange(GRID_M / 2, layout.width, GRID_M)
    ys = np.arange(GRID_M / 2, layout.height, GRID_M)
    X, Y = np.meshgrid(xs, ys)
    c = clearance(X, Y, layout)
    labels, _ = ndimage.label(c >= passage_m)  # 4-connected
    return X, Y, c, labels


def reachable(layout: Layout, passage_m: float = PASSAGE_M) -> list[bool]:
    """Per target: whether the robot's centre can go from the start to within the target's
    radius through free space (clearance >= ``passage_m`` everywhere on the way)."""
    X, Y, _, labels = free_space(layout, passage_m)
    sx, sy, _ = layout.start
    i = np.argmin((X - sx) ** 2 + (Y - sy) ** 2)
    home = labels.flat[i]
    if home == 0:
        return [False] * len(layout.targets)
    near = [(X - tx) ** 2 + (Y - ty) ** 2 <= (TARGET_RADIUS_M - GRID_M) ** 2
            for tx, ty in layout.targets]
    return [bool(np.any(labels[m] == home)) for m in near]


# --------------------------------------------------------------------------- drawing
def _partitions(rng: np.random.Generator, w: float, h: float) -> list[list[tuple]]:
    """1-3 partitions: walls across the hall with doorways, or from one side with a gap."""
    out: list[list[tuple]] = []
    used: dict[str, list[float]] = {"v": [0.0, w], "h": [0.0, h]}
    for _ in range(int(rng.integers(1, 4))):
        axis = "v" if rng.random() < w / (w + h) else "h"
        length, across = (h, w) if axis == "v" else (w, h)
        pos = round(float(rng.uniform(1.5, across - 1.5)), 2)
        if min(abs(pos - u) for u in used[axis]) < 1.5:
            continue  # too close to a wall or a partition of the same direction
        used[axis].append(pos)
        # the pieces of the line from 0 to length, with the openings left out
        if rng.random() < 0.5:  # from one side, a gap at the other end
            gap = float(rng.uniform(DOOR_MIN_M + 0.2, 2.2))
            pieces = [(0.0, length - gap)] if rng.random() < 0.5 else [(gap, length)]
        else:  # across, with one or two doorways
            doors = []
            for _ in range(int(rng.integers(1, 3))):
                dw = float(rng.uniform(DOOR_MIN_M, DOOR_MAX_M))
                d0 = float(rng.uniform(0.3, length - dw - 0.3))
                doors.append((d0, d0 + dw))
            doors.sort()
            pieces, at = [], 0.0
            for d0, d1 in doors:
                if d0 > at + 0.2:
                    pieces.append((at, d0))
                at = max(at, d1)
            if length - at > 0.2:
                pieces.append((at, length))
        for a, b in pieces:
            a, b = round(a, 2), round(b, 2)
            out.append([(pos, a), (pos, b)] if axis == "v" else [(a, pos), (b, pos)])
    return out


def _clutter(rng: np.random.Generator, w: float, h: float) -> list[dict]:
    """2-5 pillars and 1-4 crates, inside the hall."""
    obs = []
    for _ in range(int(rng.integers(2, 6))):
        r = round(float(rng.uniform(0.12, 0.3)), 2)
        obs.append({"type": "circle", "x": round(float(rng.uniform(0.8, w - 0.8)), 2),
                    "y": round(float(rng.uniform(0.8, h - 0.8)), 2), "r": r})
    for _ in range(int(rng.integers(1, 5))):
        obs.append({"type": "box", "x": round(float(rng.uniform(1.0, w - 1.0)), 2),
                    "y": round(float(rng.uniform(1.0, h - 1.0)), 2),
                    "w": round(float(rng.uniform(0.4, 0.9)), 2),
                    "h": round(float(rng.uniform(0.3, 0.7)), 2),
                    "angle_deg": round(float(rng.uniform(0, 180)), 1)})
    return obs


def _points(rng: np.random.Generator, layout: Layout, n: int, clear_m: float,
            apart_m: float, avoid: Sequence[tuple[float, float]] = (), tries: int = 400
            ) -> list[tuple[float, float]] | None:
    """``n`` points with clearance >= ``clear_m`` [m], ``apart_m`` [m] from each other and
    from ``avoid``; None if ``tries`` draws do not give them."""
    out: list[tuple[float, float]] = []
    for _ in range(tries):
        p = (round(float(rng.uniform(0.3, layout.width - 0.3)), 2),
             round(float(rng.uniform(0.3, layout.height - 0.3)), 2))
        if clearance(np.array(p[0]), np.array(p[1]), layout) < clear_m:
            continue
        if any(math.dist(p, q) < apart_m for q in (*out, *avoid)):
            continue
        out.append(p)
        if len(out) == n:
            return out
    return None


def draw_layout(rng: np.random.Generator, kind: str) -> Layout | None:
    """One draw of a layout of ``kind`` (None when its targets or start could not be
    placed); not yet checked for reachability."""
    w = round(float(rng.uniform(*SIDE_M)), 1)
    h = round(float(rng.uniform(*SIDE_M)), 1)
    walls = [[(0.0, 0.0), (w, 0.0), (w, h), (0.0, h), (0.0, 0.0)]]
    if kind in ("rooms", "mixed"):
        walls += _partitions(rng, w, h)
    obstacles = _clutter(rng, w, h) if kind in ("clutter", "mixed") else []
    layout = Layout(w, h, walls, obstacles, [], (0.0, 0.0, 0.0))
    start = _points(rng, layout, 1, 0.5, 0.0)
    if start is None:
        return None
    n = int(rng.integers(3, 7))
    targets = _points(rng, layout, n, TARGET_CLEARANCE_M, TARGET_SPACING_M, avoid=start)
    if targets is None:
        return None
    heading = round(float(rng.uniform(-180, 180)), 1)
    return Layout(w, h, walls, obstacles, targets, (*start[0], heading))


def layout_data(layout: Layout, name: str, seed: int, kind: str) -> dict:
    """The arena file's mapping of a layout."""
    outer, *parts = layout.walls
    return {
        "name": name,
        "bounds": {"xmin": 0.0, "ymin": 0.0, "xmax": layout.width, "ymax": layout.height},
        "wall_thickness": WALL_M,
        "walls": [{"points": [list(p) for p in outer[:-1]], "closed": True}]
        + [{"points": [list(p) for p in line]} for line in parts],
        "obstacles": layout.obstacles,
        "targets": [{"id": i + 1, "x": x, "y": y, "radius": TARGET_RADIUS_M}
                    for i, (x, y) in enumerate(layout.targets)],
        "starts": {"H": {"x": layout.start[0], "y": layout.start[1],
                         "theta_deg": layout.start[2]}},
        "start": "H",
        "sequence": list(range(1, len(layout.targets) + 1)),
    }


@dataclass(frozen=True)
class Generated:
    """A generated arena: its seed, kind, the validated arena, its file's mapping, and how
    many draws it took."""

    seed: int
    kind: str
    arena: Arena
    data: dict
    draws: int

    def yaml(self) -> str:
        head = (f"# generated by `cnnav arena generate --seed {self.seed} --kind {self.kind}` "
                f"(cnnav/generator.py): every target reachable from H by the robot's body\n")
        return head + yaml_dump(self.data)


def kind_of(seed: int, kind: str | None = None) -> str:
    """The kind of seed's arena: ``kind``, or one of :data:`KINDS` drawn from the seed."""
    if kind is None:
        return KINDS[int(np.random.default_rng([seed, 1]).integers(len(KINDS)))]
    if kind not in KINDS:
        raise CnnavError(f"--kind: {kind!r}: choose {', '.join(KINDS)}")
    return kind


def generate(seed: int, kind: str | None = None, tries: int = TRIES,
             body: Sequence[Sequence[float]] = P3AT_BODY) -> Generated:
    """The arena of ``seed`` (see the module docstring); CnnavError after ``tries`` failed
    draws."""
    from cnnav.robot.placement import placement_problems

    if seed < 0:
        raise CnnavError(f"--seed: must be >= 0 (got {seed})")
    if tries < 1:
        raise CnnavError(f"--tries: must be >= 1 (got {tries})")
    kind = kind_of(seed, kind)
    rng = np.random.default_rng(seed)
    name = f"generated {seed} ({kind})"
    for draw in range(1, tries + 1):
        layout = draw_layout(rng, kind)
        if layout is None or not all(reachable(layout)):
            continue
        data = layout_data(layout, name, seed, kind)
        arena = parse_arena(data, f"generated-{seed}.yaml")
        if arena_problems(arena) or placement_problems(arena, body):
            continue
        return Generated(seed, kind, arena, data, draw)
    raise CnnavError(f"--seed {seed}: no {kind} arena with every target reachable after "
                     f"{tries} draws (raise --tries, or another seed)")


def family_seeds(family: str) -> range:
    """The seeds of a family of :data:`FAMILIES`."""
    if family not in FAMILIES:
        raise CnnavError(f"--family: {family!r}: choose {', '.join(FAMILIES)}")
    return FAMILIES[family]
