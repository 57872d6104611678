"""Arena files: the shipped arenas, clear errors for bad ones, and `cnnav arena show`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from cnnav.arena import arena_file, bundled_arenas, load_arena
from cnnav.cli import app
from cnnav.config import ExperimentConfig
from cnnav.errors import ConfigError
from cnnav.robot import world
from cnnav.robot.interface import Action, Pose
from cnnav.robot.placement import load_placed_arena
from cnnav.robot.sim import SimRobot

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ("moving_target", "second_arena", "third_arena", "three_rooms")


def test_the_three_arenas_are_bundled():
    assert set(bundled_arenas()) >= set(BUNDLED)


@pytest.mark.parametrize("name", BUNDLED)
def test_shipped_arenas_load_and_their_targets_are_reachable(name):
    arena = load_placed_arena(name)
    space, labels = world.static_space(arena)
    for t in arena.targets:  # the robot is 0.2525 m half-wide: it can get its centre there
        assert world.clearance(space, (t.x, t.y), 1.0) >= 0.35, f"target {t.id}"
    assert len(arena.default_sequence()) >= 1


def test_three_rooms_matches_the_paper():
    arena = load_arena("three_rooms")
    assert (arena.bounds.width, arena.bounds.height) == (7.5, 4.5)
    assert sorted(t.id for t in arena.targets) == [1, 2, 3, 4, 5, 6]
    assert "H" in arena.starts and arena.start_pose() == Pose(2.2, 1.2, 90.0)
    second = load_arena("second_arena")
    assert second.sequence and second.sequence != arena.sequence
    assert load_arena("moving_target").moving is not None


def test_names_and_paths(tmp_path, monkeypatch):
    with arena_file("three_rooms") as packaged:
        assert packaged.is_file() and packaged.parent.name == "arenas"
        text = packaged.read_text()
    monkeypatch.chdir(tmp_path)
    (tmp_path / "three_rooms").mkdir()
    (tmp_path / "three_rooms" / "x").write_text(text)
    (tmp_path / "mine.yml").write_text(text)
    assert load_arena("three_rooms") == load_arena("three_rooms/x") == load_arena("mine.yml")
    with pytest.raises(ConfigError, match="three_rooms.yaml: file not found"):
        load_arena("three_rooms.yaml")  # a suffix makes it a file, relative to the cwd
    with pytest.raises(ConfigError) as err:
        load_arena("four_rooms")
    assert err.value.problems == [
        "four_rooms: no bundled arena of that name (bundled: moving_target, second_arena, "
        "third_arena, three_rooms); a file path needs a '/' or a .yaml suffix"
    ]


def test_the_default_arena_works_from_any_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no arenas/ here: the bundled one, by name
    c = ExperimentConfig()
    with SimRobot(c, load_arena(c.arena)) as robot:
        pose = robot.reset(rng=np.random.default_rng(0)).pose
    assert (pose.x, pose.y) == pytest.approx((2.2, 1.2))


@pytest.mark.parametrize(
    ("pose", "distance"),
    [
        (Pose(2.2, 1.25, 0.0), 1.6),  # door A, room 1 -> room 3
        (Pose(2.2, 3.55, 0.0), 1.6),  # door B, room 1 -> room 2
        (Pose(5.85, 2.95, -90.0), 1.5),  # door C, room 2 -> room 3
    ],
)
def test_the_robot_fits_through_the_doors(pose, distance):
    arena = load_arena("three_rooms")
    with SimRobot(ExperimentConfig(), arena) as robot:
        robot.reset(rng=np.random.default_rng(0), pose=pose, targets=[])
        for _ in range(round(distance / 0.25)):
            robot.act(Action(0.0, 0.25))
            r = robot.sense()
            assert not r.collided and r.moved_m == pytest.approx(0.25, abs=1e-3)


def test_the_third_arena_is_its_own_l_shaped_hall_and_the_robot_gets_everywhere():
    third = load_arena("third_arena")
    assert (third.bounds.width, third.bounds.height) == (8.0, 7.0)
    assert third.default_sequence() == (1, 2, 3) and third.start_pose() == Pose(4.5, 1.0, 90.0)
    for other in ("three_rooms", "second_arena"):
        assert load_arena(other).walls != third.walls
    # the L: the corner (5, 5) above the corridor and right of the arm is outside the hall
    space, labels = world.static_space(third)
    assert world.clearance(space, (5.0, 5.0), 3.0) > 1.5 and world.clearance(
        space, (4.0, 2.0), 3.0) < 1.5
    # every Table 4 heading from the start leaves the body clear of the walls
    body = ExperimentConfig().robot.body
    for h in ExperimentConfig().test.headings_deg:
        assert world.body_overlaps(space, labels, body, Pose(4.5, 1.0, h)) == [], h
    with SimRobot(ExperimentConfig(), third) as robot:  # through both partitions' gaps
        for pose, distance in ((Pose(4.5, 2.4, 0.0), 2.5), (Pose(2.4, 4.0, 90.0), 2.25)):
            robot.reset(rng=np.random.default_rng(0), pose=pose, targets=[])
            for _ in range(round(distance / 0.25)):
                robot.act(Action(0.0, 0.25))
                r = robot.sense()
                assert not r.collided and r.moved_m == pytest.approx(0.25, abs=1e-3), pose
    ok = CliRunner().invoke(app, ["arena", "validate", "third_arena"])
    assert ok.exit_code == 0 and ok.output.strip() == "third_arena: ok"


# --------------------------------------------------------------------------- bad files
GOOD = {
    "bounds": {"xmin": 0, "ymin": 0, "xmax": 4, "ymax": 3},
    "walls": [{"points": [[0, 0], [4, 0], [4, 3], [0, 3]], "closed": True}],
    "obstacles": [{"type": "box", "x": 2, "y": 1.5, "w": 0.5, "h": 0.5}],
    "targets": [
        {"id": 1, "x": 3.5, "y": 2.5},
        {"id": 2, "x": 3.5, "y": 0.5},
        {"id": 3, "x": 1, "y": 2.5},
    ],
    "starts": {"H": {"x": 0.8, "y": 0.8}},
}


def _with(**changes):
    data = json.loads(json.dumps(GOOD))
    for key, value in changes.items():
        node, *path = key.split("__")
        target = data
        for part in [node, *path][:-1]:
            target = target[int(part)] if isinstance(target, list) else target[part]
        last = [node, *path][-1]
        if isinstance(target, list):
            target[int(last)] = value
        else:
            target[last] = value
    return yaml.safe_dump(data)


BAD = {
    "start inside a wall": (
        _with(starts={"H": {"x": 0.1, "y": 1.5}}),
        "starts.H: the robot's body overlaps walls[0]",
    ),
    "start on an obstacle": (
        _with(starts={"H": {"x": 2.0, "y": 1.0}}),
        "starts.H: the robot's body overlaps obstacles[0] (box)",
    ),
    "target outside": (
        _with(targets__2={"id": 3, "x": 5, "y": 1}),
        "targets[2] (id 3): outside the bounds",
    ),
    "target in an obstacle": (
        _with(targets__1={"id": 2, "x": 2.1, "y": 1.4}),
        "targets[1] (id 2): inside obstacles[0] (box)",
    ),
    "target in a wall": (
        _with(targets__1={"id": 2, "x": 3.98, "y": 1.4}),
        "targets[1] (id 2): inside walls[0]",
    ),
    "degenerate polygon": (
        _with(obstacles=[{"type": "polygon", "points": [[1, 1], [2, 2], [3, 3]]}]),
        "obstacles[0] (polygon): degenerate",
    ),
    "non-convex polygon": (
        _with(
            obstacles=[{"type": "polygon", "points": [[1, 1], [3, 1], [2, 1.5], [3, 2], [1, 2]]}]
        ),
        "obstacles[0] (polygon): not convex",
    ),
    "pentagram": (
        _with(
            obstacles=[
                {
                    "type": "polygon",
                    "points": [[2, 2.5], [2.6, 0.7], [1.1, 1.8], [2.9, 1.8], [1.4, 0.7]],
                }
            ]
        ),
        "obstacles[0] (polygon): not convex",
    ),
    "moving waypoint outside": (
        _with(moving={"path": [[1, 2.5], [3.5, 2.5], [3.5, 0.5], [5, 0.5]]}),
        "moving.path[3]: outside the bounds",
    ),
    "moving leg through an obstacle": (
        _with(moving={"path": [[1, 1.5], [3.5, 1.5]]}),
        "moving.path[0]..[1]: the leg crosses obstacles[0] (box)",
    ),
    "zero-length wall": (
        _with(walls=[{"points": [[1, 1], [1, 1]]}]),
        "walls[0]: segment 0 has zero length",
    ),
    "duplicate ids": (
        _with(targets__2={"id": 1, "x": 1, "y": 2.5}),
        "targets[2] (id 1): duplicate id (also targets[0])",
    ),
    "unknown sequence id": (_with(sequence=[1, 9]), "sequence[1]: no target 9"),
    "unknown key": (_with(colour="red"), "colour: unknown key"),
    "bad field": (
        _with(targets__0={"id": 1, "x": 1, "y": 2, "radius": -1}),
        "targets[0].radius: Input should be greater than 0",
    ),
    "missing starts": (
        yaml.safe_dump({k: v for k, v in GOOD.items() if k != "starts"}),
        "starts: required key is missing",
    ),
    "unknown obstacle type": (_with(obstacles=[{"type": "cone", "x": 1, "y": 1}]), "obstacles[0]"),
    "bad bounds": (
        _with(bounds={"xmin": 4, "ymin": 0, "xmax": 0, "ymax": 3}),
        "bounds: xmax > xmin",
    ),
    "unknown start name": (_with(start="Q"), "start: no start pose named 'Q'"),
    "yaml syntax": ("bounds: {xmin: 0\ntargets: [", "YAML syntax error"),
    "not a mapping": ("- 1\n- 2\n", "the top level must be a mapping"),
}


#: problems only the simulator's shapes can see: cnnav.arena (plain data) lets them through
PLACEMENT = {
    "start inside a wall",
    "start on an obstacle",
    "target in an obstacle",
    "target in a wall",
    "moving leg through an obstacle",
}


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_bad_arenas_are_rejected_naming_file_and_element(tmp_path, case):
    text, expected = BAD[case]
    path = tmp_path / "arena.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_placed_arena(path)
    assert any(str(path) in p and expected in p for p in err.value.problems), err.value.problems
    if case in PLACEMENT:
        load_arena(path)
    else:
        with pytest.raises(ConfigError):
            load_arena(path)


def test_the_good_arena_is_good(tmp_path):
    path = tmp_path / "arena.yaml"
    path.write_text(_with())
    assert load_arena(path).name == "arena"


def test_missing_arena_file(tmp_path):
    with pytest.raises(ConfigError, match="nope.yaml: file not found"):
        load_arena(tmp_path / "nope.yaml")


# --------------------------------------------------------------------------- the CLI
runner = CliRunner()


def test_arena_show_writes_a_png(tmp_path, monkeypatch):
    out = tmp_path / "three.png"
    with arena_file("three_rooms") as packaged:
        (tmp_path / "my_rooms.yaml").write_text(packaged.read_text())
    monkeypatch.chdir(tmp_path)  # a file argument is relative to the working directory
    res = runner.invoke(
        app,
        [
            "arena",
            "show",
            "my_rooms.yaml",
            "--out",
            str(out),
            "--config",
            str(ROOT / "configs" / "default.yaml"),
        ],
    )
    assert res.exit_code == 0, res.output
    assert res.output.strip() == str(out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000


def test_arena_show_without_out_makes_a_run_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(
        app,
        [
            "arena",
            "show",
            "moving_target",
            "--config",
            str(ROOT / "configs" / "default.yaml"),
            "--set",
            f"output_dir={tmp_path / 'runs'}",
        ],
    )
    assert res.exit_code == 0, res.output
    png = Path(res.output.strip())
    assert png.name == "arena.png" and png.read_bytes()[:4] == b"\x89PNG"
    manifest = json.loads((png.parent / "manifest.json").read_text())
    assert manifest["command"] == "arena-show" and manifest["status"] == "complete"
    assert yaml.safe_load((png.parent / "config.yaml").read_text())["arena"] == "moving_target"


def test_arena_commands_report_bad_files_in_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(_with(targets__2={"id": 3, "x": 5, "y": 1}))
    res = runner.invoke(app, ["arena", "validate", str(bad)])
    assert res.exit_code == 2
    assert f"error: {bad}: targets[2] (id 3): outside the bounds" in res.output
    assert "Traceback" not in res.output
    walled = tmp_path / "walled.yaml"
    walled.write_text(_with(starts={"H": {"x": 0.1, "y": 1.5}}))
    res = runner.invoke(app, ["arena", "validate", str(walled)])
    assert res.exit_code == 2
    assert f"error: {walled}: starts.H: the robot's body overlaps walls[0]" in res.output
    res = runner.invoke(
        app,
        [
            "arena",
            "show",
            str(bad),
            "--out",
            str(tmp_path / "x.png"),
            "--config",
            str(ROOT / "configs" / "default.yaml"),
        ],
    )
    assert res.exit_code == 2 and not (tmp_path / "x.png").exists()
    ok = runner.invoke(app, ["arena", "validate", "second_arena"])
    assert ok.exit_code == 0 and ok.output.strip() == "second_arena: ok"
    unknown = runner.invoke(app, ["arena", "validate", "fourth_arena"])
    assert unknown.exit_code == 2 and "bundled: moving_target, second_arena" in unknown.output
