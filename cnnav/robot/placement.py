"""Is an arena fit for a run? Targets, start poses and moving-target waypoints checked against
the simulator's own pymunk shapes, so that what is accepted is what the robot meets.

:mod:`cnnav.arena` validates the data (schema, shapes, ids, bounds) without physics; this module
adds the checks that need the world, and :func:`check_runnable` those of a whole config (every
arena it names, its sequences' targets). Problems are reported as ``FILE: element: message``, e.g.
``arena.yaml: starts.H: the robot's body overlaps walls[0]``.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from cnnav.arena import Arena, Target, arena_file, load_arena
from cnnav.config import P3AT_BODY, PATH_KEYS, ExperimentConfig
from cnnav.errors import ConfigError, located
from cnnav.robot import world


def placement_problems(arena: Arena, body: Sequence[Sequence[float]]) -> list[tuple[str, str]]:
    """Targets and waypoints inside walls or obstacles, start poses where the robot's body
    polygon ``body`` [m] (config ``robot.body``) overlaps one, moving-target legs that cross
    one; as (element, message) pairs. Expects an arena from :func:`cnnav.arena.parse_arena`
    (its points inside the bounds, its shapes not degenerate)."""
    space, labels = world.static_space(arena)
    out = []
    for i, t in enumerate(arena.targets):
        if inside := world.inside(space, labels, (t.x, t.y)):
            out.append((f"targets[{i}] (id {t.id})", f"inside {inside}"))
    for name, s in arena.starts.items():
        if hits := world.body_overlaps(space, labels, body, s.pose()):
            out.append((f"starts.{name}", f"the robot's body overlaps {', '.join(hits)}"))
    if arena.moving is not None:
        path = list(arena.moving.path or ())
        for i, p in enumerate(path):
            if inside := world.inside(space, labels, p):
                out.append((f"moving.path[{i}]", f"inside {inside}"))
        legs = list(zip(path[:-1], path[1:], strict=True))
        if arena.moving.loop and len(path) > 2:
            legs.append((path[-1], path[0]))
        for i, (p, q) in enumerate(legs):
            hit = space.segment_query_first(p, q, 0.0, world.wall_filter())
            if hit is not None:
                j = (i + 1) % len(path)
                label = labels.get(id(hit.shape), "a wall")
                out.append((f"moving.path[{i}]..[{j}]", f"the leg crosses {label}"))
    return out


def check_placement(
    arena: Arena, body: Sequence[Sequence[float]], source: str | Path
) -> None:
    """Raise ConfigError, one line per problem naming ``source`` and the element, if
    :func:`placement_problems` finds any."""
    if problems := placement_problems(arena, body):
        raise ConfigError(*(located(source, where, msg) for where, msg in problems))


def load_placed_arena(path: str | Path, body: Sequence[Sequence[float]] | None = None) -> Arena:
    """An arena loaded for a run (a bundled one by name, or a file): :func:`cnnav.arena.load_arena`,
    then :func:`check_placement` with ``body`` (default: the P3-AT's polygon). Raises
    ConfigError naming the file and the element."""
    body = tuple(tuple(float(v) for v in p) for p in (P3AT_BODY if body is None else body))
    with arena_file(path) as file:
        try:
            st = os.stat(file)  # a changed file is read again
        except OSError:  # load_arena names the file and the problem
            return _placed_arena.__wrapped__(str(file), 0, 0, body)
        return _placed_arena(str(file), st.st_mtime_ns, st.st_size, body)


@functools.lru_cache(maxsize=32)
def _placed_arena(file: str, mtime_ns: int, size: int, body) -> Arena:
    """:func:`load_placed_arena` of one file version, once per process: a compare's worker
    runs ~50 episodes in a few arenas, and parsing and checking an arena costs ~5 ms (the
    arena is frozen, so the episodes can share it)."""
    arena = load_arena(file)
    check_placement(arena, body, Path(file))
    return arena


def random_free_targets(arena: Arena, clearance_m: float, rng: np.random.Generator,
                        first_id: int = 1, tries: int = 10_000) -> Iterator[Target]:
    """Endless targets, each at a uniformly random point of the arena's bounds that is at
    least ``clearance_m`` [m] from every wall and obstacle, with the radius of the arena's
    first target; ids count up from ``first_id``. Drawn lazily from ``rng``, one when the
    previous one is found (paper §4.1-4.2: "six targets randomly placed", "when the target is
    found it is switched off and another target appears in the arena"). ConfigError when
    ``tries`` draws in a row find no such point."""
    space, _ = world.static_space(arena)
    b, radius, n = arena.bounds, arena.targets[0].radius, first_id
    while True:
        for _ in range(tries):
            x, y = float(rng.uniform(b.xmin, b.xmax)), float(rng.uniform(b.ymin, b.ymax))
            if world.clearance(space, (x, y), clearance_m) >= clearance_m:
                break
        else:
            raise ConfigError(f"arena {arena.name!r}: no free point {clearance_m} m from every "
                              f"wall in {tries} draws (learning.target_clearance_m)")
        yield Target(id=n, x=x, y=y, radius=radius)
        n += 1


def pose_problem(arena: Arena, body: Sequence[Sequence[float]], pose, tolerance_m: float
                 ) -> str | None:
    """Why the robot cannot be placed at ``pose`` in ``arena`` (None if it can): its position
    outside the bounds, or the body polygon ``body`` [m] overlapping a wall or an obstacle
    by ``tolerance_m`` [m] or more (the simulator's reset refuses that)."""
    if not arena.bounds.contains(pose.x, pose.y):
        return f"({pose.x:g}, {pose.y:g}) is outside the arena's bounds"
    space, labels = world.static_space(arena)
    if hits := world.body_overlaps(space, labels, body, pose, tolerance_m):
        return f"the robot's body overlaps {', '.join(hits)}"
    return None


def check_runnable(config: ExperimentConfig, source: str | Path, overridden=()) -> None:
    """What a run checks beyond the config's own values, for ``cnnav config validate``: every
    arena of :data:`PATH_KEYS` loads and fits the robot's body, the named sequences' targets
    are in the learning arena, the moving-target arena has its ``moving`` section. Raises
    ConfigError, one ``SOURCE: key: problem`` line per problem (``--set: key: ...`` for the
    keys in ``overridden``)."""
    def located_at(key: str, problem: str) -> str:
        by_set = any(key == p or key.startswith(p + ".") for p in overridden)
        return located("--set" if by_set else source, key, problem)

    problems, arenas = [], {}
    for key in PATH_KEYS:
        value = config
        for part in key:
            value = getattr(value, part)
        if value is None:
            continue
        name = ".".join(key)
        try:
            arenas[name] = load_placed_arena(value, config.robot.body)
        except ConfigError as exc:
            problems += [located_at(name, p) for p in exc.problems]
    learning = arenas.get("arena")
    if learning is not None:
        known = {t.id for t in learning.targets}
        for seq, ids in config.test.sequences.items():
            if missing := [i for i in ids if i not in known]:
                problems.append(located_at(f"test.sequences.{seq}", f"targets {missing} "
                                        f"are not in the arena {learning.name!r} (it has "
                                        f"{sorted(known)})"))
    moving = arenas.get("test.moving_arena")
    if moving is not None and moving.moving is None:
        problems.append(located_at("test.moving_arena", f"{config.test.moving_arena}: "
                                "the moving-target scenario needs an arena with a `moving` "
                                "section"))
    if problems:
        raise ConfigError(*problems)
