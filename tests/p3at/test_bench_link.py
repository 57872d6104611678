"""The bench row of issue 13: actions over the link against the emulated MobileSim."""

from cnnav.bench.link import bench_link


def test_bench_link_measures_time_and_errors_against_the_true_pose(config):
    got = bench_link(config, n_actions=4, speed=4.0)
    assert got["n_actions"] == 4
    # four times real time: the wall time is a quarter of the robot's (<= 2 s an action)
    assert 0.1 < got["link_s_per_action"] <= got["link_max_s"] <= 0.75
    assert got["link_heading_err_deg"] <= 2.0 and got["link_distance_err_mm"] <= 10.0
