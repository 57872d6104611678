"""run_bench: rows in table order, the parallel-kernel rows measured last, opt-in rows only
by name."""

import cnnav.bench as bench
from cnnav.bench import BenchRow


def test_parallel_rows_run_last_and_keep_their_place(monkeypatch, config):
    calls = []

    def fake(name):
        def run(cfg):
            calls.append(name)
            return BenchRow(name, name, 1.0, "s", "", None)

        run.__name__ = f"bench_{name}"
        return run

    names = ("settle_single", "settle_batch", "basins", "world", "learn", "compare")
    monkeypatch.setattr(bench, "BENCHES", tuple(fake(n) for n in names))
    rows = bench.run_bench(config)
    assert [r.key for r in rows] == ["settle_single", "settle_batch", "basins", "world", "learn"]
    assert calls == ["settle_single", "world", "learn", "settle_batch", "basins"]
    calls.clear()
    assert [r.key for r in bench.run_bench(config, only=["compare", "basins"])] == \
        ["basins", "compare"]
    assert calls == ["compare", "basins"]
