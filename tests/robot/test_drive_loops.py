"""The compiled motion loops (cnnav/robot/drive_loops.py): CPython's hypot to the bit, the
body's struct read where Chipmunk's getters read it, and the simulator with and without the
loops giving the same readings bit for bit (with and against the plain pymunk version:
tests/robot/test_sim_fastpath.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_sim_fastpath import ARENAS, _readings

from cnnav.robot import drive_loops, world


def _hypot_cases(rng, n):
    yield rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)  # speeds, moves [m/s, m]
    yield rng.uniform(-1, 1, n) * 1e-3, rng.uniform(-1, 1, n) * 1e-3  # a step's moves
    e = rng.integers(-300, 300, (2, n))
    yield rng.normal(size=n) * 10.0 ** e[0], rng.normal(size=n) * 10.0 ** e[1]  # any scale
    x = rng.normal(size=n) * 10.0 ** rng.integers(-12, 12, n)
    yield x, x * (1 + rng.normal(size=n) * 1e-9)  # near-equal coordinates
    yield rng.uniform(0, 0.5, n), np.zeros(n)  # one coordinate 0: the other's magnitude
    yield np.zeros(n), -rng.uniform(0, 0.5, n)


@pytest.mark.skipif(not drive_loops.supported(), reason="no compiled loops on this platform")
def test_py_hypot_is_cpythons_hypot_to_the_bit():
    rng = np.random.default_rng(5)
    for a, b in _hypot_cases(rng, 100_000):
        pairs = list(zip(a.tolist(), b.tolist(), strict=True))
        got = np.array([drive_loops.py_hypot(x, y) for x, y in pairs])
        want = np.array([math.hypot(x, y) for x, y in pairs])
        assert (got.view(np.int64) == want.view(np.int64)).all()
    for special in ((math.inf, math.nan), (math.nan, 1.0), (-math.inf, 2.0), (0.0, -0.0)):
        got, want = drive_loops.py_hypot(*special), math.hypot(*special)
        assert got == want or (math.isnan(got) and math.isnan(want))


@pytest.mark.skipif(not drive_loops.supported(), reason="no compiled loops on this platform")
def test_the_body_struct_is_read_where_chipmunks_getters_read(config, three_rooms):
    lay = drive_loops.body_layout()
    assert lay is not None  # found and checked on a test body
    w = world.build_world(three_rooms, config.robot.body, config.sim)
    assert w.loops is not None and (w.loops.lay == lay).all()
    cp = world._cp
    rng = np.random.default_rng(0)
    for v, omega in rng.uniform(-1, 1, (300, 2)).tolist():
        w.drive(v, omega, config.sim.substep_s)  # into the walls too: contacts change it
        p, vel, rot = (cp.cpBodyGetPosition(w.cp_body), cp.cpBodyGetVelocity(w.cp_body),
                       cp.cpBodyGetRotation(w.cp_body))
        mem = w.loops.mem
        assert drive_loops._position(mem, lay) == (p.x, p.y)
        assert (mem[lay[1]], mem[lay[1] + 1], mem[lay[0]], mem[lay[0] + 1]) == \
            (vel.x, vel.y, rot.x, rot.y)


@pytest.mark.parametrize("name", ARENAS)
def test_the_simulator_with_and_without_the_compiled_loops_is_the_same(name, monkeypatch):
    fast, got = _readings(name, True, 300, seed=21)
    assert fast.world.loops is not None or not drive_loops.supported()
    monkeypatch.setattr(drive_loops, "body_layout", lambda: None)
    python, want = _readings(name, True, 300, seed=21)
    assert python.world.loops is None and python.world._cp_ok  # the Python fast path
    assert got == want  # every reading (pose, sonar, collisions, targets, time) and the rng
    assert any(r.collided for r in got[1:-1])
