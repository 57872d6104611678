"""The arena as a MobileSim .map: the lines are where cnnav's walls have their faces."""

from __future__ import annotations

import math

import pytest
from armap import read_armap

from cnnav.arena import parse_arena
from cnnav.p3at.mapfile import CIRCLE_SIDES, capsule_outline, map_lines, map_text
from cnnav.robot.interface import Pose


def test_a_wall_segment_becomes_the_outline_of_its_thickness():
    sides = capsule_outline((0.0, 0.0), (2.0, 0.0), 0.05)
    flat = [v for a, b in sides for v in (*a, *b)]
    assert flat == pytest.approx([-0.05, 0.05, 2.05, 0.05, 2.05, 0.05, 2.05, -0.05,
                                  2.05, -0.05, -0.05, -0.05, -0.05, -0.05, -0.05, 0.05])  # fmt: skip


def test_map_text_has_the_header_the_lines_in_mm_and_the_home():
    arena = parse_arena(
        {
            "bounds": {"xmin": 0, "ymin": 0, "xmax": 4, "ymax": 3},
            "walls": [{"points": [[0, 0], [4, 0]], "thickness": 0.2}],
            "obstacles": [{"type": "box", "x": 2, "y": 2, "w": 0.4, "h": 0.2},
                          {"type": "circle", "x": 3, "y": 1, "r": 0.1}],
            "targets": [{"id": 1, "x": 1, "y": 1}],
            "starts": {"S": {"x": 1, "y": 1.5, "theta_deg": -30}},
        },
        "t.yaml",
    )  # fmt: skip
    assert len(map_lines(arena)) == 4 + 4 + CIRCLE_SIDES
    text = map_text(arena, Pose(1.0, 1.5, -30.0)).splitlines()
    i = text.index("LINES")
    body = text[i + 1 : text.index("DATA")]
    assert f"NumLines: {len(body)}" in text
    assert body[0] == "-100 100 4100 100"  # the wall's top face, 0.1 m above its axis, in mm
    assert "1800 1900 2200 1900" in body  # the box's bottom edge
    assert 'Cairn: RobotHome 1000 1500 -30.0 "" ICON "start"' in text
    assert "LineMinPos: -100 -100" in text and "LineMaxPos: 4100 2100" in text
    radius = [math.hypot(int(v[0]) / 1000 - 3, int(v[1]) / 1000 - 1)
              for v in (ln.split() for ln in body[8:])]  # fmt: skip
    assert min(radius) >= 0.1 - 1e-3  # the polygon lies around the disc


def test_the_strict_reader_refuses_what_amrisim_refused():
    good = "2D-Map\nMinPos: 0 0\nMaxPos: 10 10\nNumPoints: 1\nLineMinPos: 0 0\n" \
           "LineMaxPos: 10 10\nNumLines: 1\nLINES\n0 0 10 10\nDATA\n0 0\n"  # fmt: skip
    assert read_armap(good)["points"] == [[0, 0]]
    for bad, why in [
        (good.replace("NumPoints: 1", "NumPoints: 0").replace("DATA\n0 0\n", "DATA\n"),
         "NumPoints"),  # the map cnnav wrote before issue 25
        (good.replace("MinPos: 0 0\n", "MinPos: 0\n", 1), "MinPos"),
        (good.replace("NumLines: 1", "NumLines: one"), "NumLines"),
        (good.replace("DATA\n0 0", "DATA\n0 0 1"), "point"),
        (good.replace("2D-Map", "2D-map"), "2D-Map"),
        (good.replace("DATA\n0 0", "DATA\n50 0"), "outside"),
    ]:  # fmt: skip
        with pytest.raises(ValueError, match=why):
            read_armap(bad)


def test_the_exported_three_room_map_reads_back_strictly(three_rooms):
    home = three_rooms.start_pose()
    got = read_armap(map_text(three_rooms, home))
    assert got["head"]["NumPoints:"] == [1] and len(got["points"]) == 1
    assert got["lines"] == [[round(v * 1000) for v in (*a, *b)] for a, b in map_lines(three_rooms)]
    x, y = got["points"][0]
    assert [x, y] == got["lines"][0][:2]  # the point lies on a wall: no obstacle of its own
    cairn = got["head"]["Cairn:"][0]
    assert cairn[:4] == ["RobotHome", str(round(home.x * 1000)), str(round(home.y * 1000)),
                         f"{home.theta_deg:.1f}"]  # fmt: skip
