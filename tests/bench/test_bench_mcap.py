from cnnav.bench.mcap import bench_mcap


def test_bench_mcap_reports_figures():
    out = bench_mcap(n=200)
    assert set(out) == {"mcap_us_per_action", "mcap_kib_per_1000_actions"}
    assert out["mcap_us_per_action"] > 0
    assert out["mcap_kib_per_1000_actions"] > 10  # a real file was written and measured
