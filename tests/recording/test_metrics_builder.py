"""The generated /metrics builder gives the messages of the plan-based reference."""

from __future__ import annotations

import dataclasses

from cnnav.bench.mcap import bench_arena, synthetic_records
from cnnav.config import ExperimentConfig
from cnnav.recording.mcap_log import metrics_message, metrics_message_plain
from cnnav.recording.schemas import metric_quantities


def test_generated_metrics_message_equals_the_plan():
    recs = synthetic_records(ExperimentConfig(), bench_arena(), 300)
    # optional values absent and present: no target heard, no afferent update, a phase
    recs.append(dataclasses.replace(recs[0], after=dataclasses.replace(
        recs[0].after, target_phase_deg=None, target_distance_m=None, active_target=None,
        target_bearing_deg=None)))
    seen_absent = 0
    keys = {q.key for q in metric_quantities()}
    for n, rec in enumerate(recs):
        got, want = metrics_message(rec, n), metrics_message_plain(rec, n)
        assert list(got.items()) == list(want.items())  # same keys, order and values
        assert set(got) <= keys
        seen_absent += len(keys) - len(got)
    assert seen_absent > 0
