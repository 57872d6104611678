"""Speed of the MCAP log, on synthetic StepRecords (no simulator, no controller).

:func:`synthetic_records` makes plausible records: a random walk of 0.25 m steps inside the
arena bounds, ranges in [0.15, 5] m, a target found every ~40 actions. :func:`bench_mcap`
times :class:`~cnnav.recording.mcap_log.McapRecorder` on them, close() included.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np

from cnnav.arena import Arena, parse_arena
from cnnav.config import ExperimentConfig
from cnnav.model.controller import Decision, Outcome
from cnnav.model.reward import Reward
from cnnav.model.selection import PatternState
from cnnav.records import StepRecord
from cnnav.robot.interface import Action, Pose, Reading, wrap_deg

BENCH_ARENA = {
    "name": "bench box",
    "bounds": {"xmin": 0, "ymin": 0, "xmax": 6, "ymax": 4},
    "walls": [{"points": [[0, 0], [6, 0], [6, 4], [0, 4]], "closed": True}],
    "obstacles": [
        {"type": "box", "x": 3, "y": 2, "w": 0.6, "h": 0.4, "angle_deg": 15},
        {"type": "circle", "x": 4.5, "y": 1, "r": 0.2},
        {"type": "polygon", "points": [[1, 3], [1.6, 3], [1.3, 3.5]]},
    ],
    "targets": [
        {"id": 1, "x": 0.8, "y": 3.3},
        {"id": 2, "x": 5.2, "y": 3.3},
        {"id": 3, "x": 5.2, "y": 0.7},
    ],
    "starts": {"H": {"x": 1.0, "y": 1.0, "theta_deg": 0}},
}


def bench_arena() -> Arena:
    """A small arena with every kind of wall and obstacle (built in code, no file)."""
    return parse_arena(BENCH_ARENA, "bench")


def _reading(rng, pose: Pose, t: float, ring: int, active, xy, found=(), collided=False):
    sonar = tuple(float(v) for v in rng.uniform(0.15, 5.0, ring))
    detected = bool(xy is not None and pose.distance_to(*xy) < 3.0)
    bearing = pose.bearing_to(*xy) if xy is not None else None
    return Reading(
        d_front=min(sonar[3:5]), d_left=min(sonar[1:3]), d_right=min(sonar[5:7]), sonar=sonar,
        target_detected=detected,
        target_phase_deg=bearing if detected else None,
        target_distance_m=pose.distance_to(*xy) if detected else None,
        pose=pose, target_bearing_deg=bearing, target_xy=xy, active_target=active,
        collided=collided, new_contact=collided, targets_found=tuple(found), done=False,
        turned_deg=0.0, moved_m=0.25, time_s=t,
    )  # fmt: skip


def synthetic_records(
    config: ExperimentConfig, arena: Arena, n: int, seed: int = 0, dt_s: float = 0.7
) -> list[StepRecord]:
    """``n`` plausible StepRecords of a learn phase, ``dt_s`` simulated seconds apart."""
    rng = np.random.default_rng(seed)
    b = arena.bounds
    ring = len(config.robot.sonar.ring)
    order = [t.id for t in arena.targets]
    pose = arena.start_pose()
    k = 0
    active = order[0]
    xy = (arena.target(active).x, arena.target(active).y)
    before = _reading(rng, pose, 0.0, ring, active, xy)
    out = []
    for step in range(n):
        a_f = float(rng.uniform(-90, 90))
        th = wrap_deg(pose.theta_deg + a_f)
        x = min(max(pose.x + 0.25 * math.cos(math.radians(th)), b.xmin + 0.3), b.xmax - 0.3)
        y = min(max(pose.y + 0.25 * math.sin(math.radians(th)), b.ymin + 0.3), b.ymax - 0.3)
        pose = Pose(x, y, th)
        found = ()
        if step % 40 == 39:
            found = (active,)
            k += 1
            active = order[k % len(order)]
            xy = (arena.target(active).x, arena.target(active).y)
        t = (step + 1) * dt_s
        after = _reading(rng, pose, t, ring, active, xy, found, bool(rng.random() < 0.05))
        u = rng.uniform(-1, 1, 6)
        kw = rng.uniform(0, 1, 3)
        g = rng.normal(0, 0.1, 3)
        code = int(rng.integers(0, 1 << 16))
        new_pattern = bool(rng.random() < 0.01)
        settle_time = float(rng.uniform(18, 94))
        sigma = float(0.99 ** (step / 10))
        rotations = (float(rng.uniform(-90, 90)), float(rng.uniform(-90, 90)),
                     float(rng.uniform(-90, 90)))
        decision = Decision(
            stimuli=tuple(float(v) for v in u), sn=tuple(float(v) for v in u * 1.1), code=code,
            new_pattern=new_pattern, settled=True, settle_time=settle_time,
            k=tuple(kw.tolist()), noise=tuple(g.tolist()),
            sigma=sigma, rotations=rotations, phase=0.0, phase_noise=0.0,
            action=Action(a_f, 0.25), reflex=False,
            entry=PatternState(code=code, k=kw.copy(), sigma=sigma),
        )
        rf, rf_o, rf_a, rf_p = (float(v) for v in rng.normal(size=4))
        r_f, r_l, r_r = (float(-v) for v in rng.random(3))
        outcome = Outcome(
            reward=Reward(rf, rf_o, rf_a, rf_p, r_f, r_l, r_r), drf=float(rng.normal()),
            efferent=bool(rng.random() < 0.3),
            afferent=("o", "F", "L", "R", "p", None)[int(rng.integers(0, 6))],
        )
        out.append(StepRecord(step=step, phase="learn", before=before, decision=decision,
                              outcome=outcome, n_patterns=int(min(39, 1 + step // 50)),
                              after=after))
        before = after
    return out


def bench_mcap(n: int = 5000, compression: str = "zstd") -> dict:
    """Time the MCAP recorder on ``n`` synthetic actions.

    Returns ``mcap_us_per_action`` [us] (record() of every action plus close(), divided by
    ``n``) and ``mcap_kib_per_1000_actions`` [KiB] of the file.
    """
    from cnnav.recording.mcap_log import McapRecorder

    config = ExperimentConfig()
    arena = bench_arena()
    recs = synthetic_records(config, arena, n)
    with tempfile.TemporaryDirectory(prefix="cnnav-bench-") as tmp:
        path = Path(tmp) / "bench.mcap"
        rec = McapRecorder(path, config, arena, {"bench": "1"}, compression=compression)
        t0 = time.perf_counter()
        for r in recs:
            rec.record(r)
        rec.close()
        dt = time.perf_counter() - t0
        size = path.stat().st_size
    return {
        "mcap_us_per_action": dt / n * 1e6,
        "mcap_kib_per_1000_actions": size / n * 1000 / 1024,
    }
