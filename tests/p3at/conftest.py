"""Fixtures of the P3-AT tests: the default config, arenas, emulators that are always stopped."""

from __future__ import annotations

import pytest

from cnnav.arena import Arena, parse_arena
from cnnav.p3at.emulator import Emulator


@pytest.fixture
def corridor() -> Arena:
    """A 6 x 3 m room with a wall across at x = 3 (face at 2.95); the robot starts at (1, 1.5)
    facing it; target 1 lies 0.5 m ahead, target 2 behind."""
    return parse_arena(
        {
            "bounds": {"xmin": 0, "ymin": 0, "xmax": 6, "ymax": 3},
            "walls": [
                {"points": [[0, 0], [6, 0], [6, 3], [0, 3]], "closed": True},
                {"points": [[3, 0.3], [3, 2.7]]},
            ],
            "targets": [
                {"id": 1, "x": 1.5, "y": 1.5, "radius": 0.3},
                {"id": 2, "x": 0.6, "y": 2.4, "radius": 0.3},
            ],
            "starts": {"S": {"x": 1.0, "y": 1.5, "theta_deg": 0}},
        },
        "corridor.yaml",
    )


@pytest.fixture
def emulators():
    """emulators(config, arena, **kw) -> Emulator (not yet serving); all stopped afterwards."""
    made: list[Emulator] = []

    def make(config, arena, **kw) -> Emulator:
        emu = Emulator(config, arena, **kw)
        made.append(emu)
        return emu

    yield make
    for emu in made:
        emu.stop()


@pytest.fixture
def mobilesim(emulators, config, three_rooms):
    """A TCP emulator in three_rooms: (emulator, "127.0.0.1:PORT")."""
    emu = emulators(config, three_rooms)
    port = emu.serve_tcp(0)
    return emu, f"127.0.0.1:{port}"


@pytest.fixture
def corridor_free() -> Arena:
    """An empty 8 x 3 m room; the robot starts at (1, 1.5) facing +x with 6 m free ahead."""
    return parse_arena(
        {
            "bounds": {"xmin": 0, "ymin": 0, "xmax": 8, "ymax": 3},
            "walls": [{"points": [[0, 0], [8, 0], [8, 3], [0, 3]], "closed": True}],
            "targets": [{"id": 1, "x": 7.0, "y": 0.6, "radius": 0.3}],
            "starts": {"S": {"x": 1.0, "y": 1.5, "theta_deg": 0}},
        },
        "corridor_free.yaml",
    )
