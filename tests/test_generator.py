"""The arena generator: seeded, valid, reachable; its reachability check can say no."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from cnnav.arena import load_arena
from cnnav.cli import app
from cnnav.errors import CnnavError
from cnnav.generator import (
    FAMILIES,
    WALL_M,
    Layout,
    clearance,
    generate,
    kind_of,
    reachable,
)
from cnnav.robot import world
from cnnav.robot.placement import load_placed_arena


def test_one_seed_one_arena():
    a, b = generate(1000), generate(1000)
    assert a.yaml() == b.yaml() and a.arena == b.arena
    assert generate(1001).yaml() != a.yaml()
    assert generate(1000, "clutter").yaml() != generate(1000, "rooms").yaml()


def test_every_family_arena_is_valid_reachable_and_at_the_papers_scale(tmp_path):
    kinds = set()
    for seed in (*FAMILIES["validation"], *FAMILIES["test"]):
        g = generate(seed)
        kinds.add(g.kind)
        a = g.arena
        assert 5.0 <= a.bounds.width <= 9.0 and 5.0 <= a.bounds.height <= 9.0
        assert 3 <= len(a.targets) <= 6 and a.default_sequence() == tuple(
            range(1, len(a.targets) + 1))
        space, _ = world.static_space(a)  # the simulator's own shapes
        for t in a.targets:  # >= 0.5 m from every wall and obstacle
            assert t.radius == 0.4 and world.clearance(space, (t.x, t.y), 1.0) >= 0.5 - 1e-9
        path = tmp_path / f"{seed}.yaml"
        path.write_text(g.yaml())
        assert load_placed_arena(str(path)) == load_arena(path)  # arena validate passes
    assert kinds == {"rooms", "clutter", "mixed"}


def _box_room(door_m: float | None) -> Layout:
    """A 6 x 6 hall with a closed 2 x 2 room in a corner (a doorway of ``door_m`` in its
    wall, or none), the start outside, a target inside."""
    walls = [[(0.0, 0.0), (6.0, 0.0), (6.0, 6.0), (0.0, 6.0), (0.0, 0.0)],
             [(4.0, 6.0), (4.0, 4.0)]]
    if door_m is None:
        walls.append([(4.0, 4.0), (6.0, 4.0)])
    else:
        walls.append([(4.0, 4.0), (6.0 - door_m - 0.5, 4.0)])
        walls.append([(6.0 - 0.5, 4.0), (6.0, 4.0)])
    return Layout(6.0, 6.0, walls, [], [(5.0, 5.0), (1.0, 5.0)], (1.0, 1.0, 0.0))


def test_reachability_needs_a_doorway_the_robot_fits_through():
    assert reachable(_box_room(None)) == [False, True]
    assert reachable(_box_room(1.0)) == [True, True]
    assert reachable(_box_room(0.5)) == [False, True]  # 0.5 m: narrower than the P3-AT
    # a pillar on the start: nothing is reachable
    blocked = _box_room(1.0)
    pillar = Layout(6, 6, blocked.walls, [{"type": "circle", "x": 1.0, "y": 1.0, "r": 0.5}],
                    blocked.targets, blocked.start)
    assert reachable(pillar) == [False, False]


def test_clearance_is_the_distance_to_the_nearest_surface():
    lay = Layout(6.0, 6.0, [[(0.0, 0.0), (6.0, 0.0)]],
                 [{"type": "circle", "x": 3.0, "y": 3.0, "r": 0.5},
                  {"type": "box", "x": 5.0, "y": 3.0, "w": 1.0, "h": 0.4, "angle_deg": 90.0}],
                 [], (0, 0, 0))
    pts = np.array([[1.0, 1.0], [3.0, 4.0], [3.0, 3.0], [5.0, 4.0], [5.0, 3.0]])
    c = clearance(pts[:, 0], pts[:, 1], lay)
    assert c[0] == pytest.approx(1.0 - WALL_M / 2)  # the wall
    assert c[1] == pytest.approx(0.5)  # the circle
    assert c[2] == pytest.approx(-0.5)  # its centre: inside
    assert c[3] == pytest.approx(0.5)  # the box, turned: 1 m along y
    assert c[4] == pytest.approx(-0.2)  # inside it: 0.2 m to its side


def test_bad_arguments_are_refused():
    with pytest.raises(CnnavError, match="--kind: 'maze'"):
        generate(1000, "maze")
    with pytest.raises(CnnavError, match="--tries"):
        generate(1000, tries=0)
    with pytest.raises(CnnavError, match="--seed"):
        generate(-1)
    # a seed whose first draw fails, with one try: a clear message, not a hang
    failing = next(s for s in range(3000, 3200) if generate(s).draws > 1)
    with pytest.raises(CnnavError, match=f"--seed {failing}: .* after 1 draws"):
        generate(failing, tries=1)
    assert kind_of(5, "rooms") == "rooms" and kind_of(5) in ("rooms", "clutter", "mixed")


def test_arena_generate_writes_a_file_and_refuses_to_overwrite(tmp_path):
    runner = CliRunner()
    out = tmp_path / "a.yaml"
    r = runner.invoke(app, ["arena", "generate", "--seed", "2000", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert out.read_text() == generate(2000).yaml()
    r = runner.invoke(app, ["arena", "validate", str(out)])
    assert r.exit_code == 0 and "ok" in r.output
    before = out.read_text()
    r = runner.invoke(app, ["arena", "generate", "--seed", "2001", "--out", str(out)])
    assert r.exit_code == 2 and "exists" in r.output and out.read_text() == before
    r = runner.invoke(app, ["arena", "generate", "--seed", "1", "--kind", "maze",
                            "--out", str(tmp_path / "b.yaml")])
    assert r.exit_code == 2 and "--kind" in r.output and not (tmp_path / "b.yaml").exists()
    r = runner.invoke(app, ["arena", "generate", "--out", str(tmp_path / "c.yaml")])
    assert r.exit_code == 2 and "--seed N or --family" in r.output
    fam = tmp_path / "fam"
    r = runner.invoke(app, ["arena", "generate", "--family", "validation", "--out", str(fam)])
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in fam.iterdir()) == [f"{s}.yaml" for s in FAMILIES["validation"]]
    r = runner.invoke(app, ["arena", "generate", "--family", "nosuch", "--out", str(tmp_path / "d")])
    assert r.exit_code == 2 and "--family" in r.output and not (tmp_path / "d").exists()
