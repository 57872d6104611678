"""The world benchmark runs and reports what it did (no timing assertions)."""

from __future__ import annotations

from cnnav.bench.world import bench_world


def test_bench_world_reports(config):
    a = bench_world(config, n_actions=150, seed=1)
    b = bench_world(config, n_actions=150, seed=1)
    assert a["world_actions_per_s"] > 0 and a["n_actions"] == 150
    assert a["substeps_per_action"] > 1
    assert (a["collisions"], a["targets_found"]) == (b["collisions"], b["targets_found"])
