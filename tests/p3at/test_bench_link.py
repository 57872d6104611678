"""The bench rows of issues 13 and 25: actions over the link against the emulated AMRISim."""

from cnnav.bench.link import _add, bench_link


def test_bench_link_measures_time_and_errors_against_the_true_pose(config):
    got = bench_link(config, n_actions=4, speed=4.0)
    assert got["n_actions"] == 4 and got["link"]["actions"] == 4
    # the robot's time (SIPs): a 90 deg turn and 0.25 m on AMRISim's P3-AT take ~4 s
    assert 1.5 < got["link_s_per_action"] <= got["link_max_s"] <= 8.0
    assert got["link_heading_err_deg"] <= 2.0 and got["link_distance_err_mm"] <= 10.0
    assert got["link"]["outside_tolerance"] == 0 and got["link"]["blocked"] == 0  # open floor


def test_motion_summaries_add_up():
    a = {"actions": 2, "outside_tolerance": 1, "blocked": 0, "oscillations": 0, "not_moving": 1,
         "timeouts": 0, "reversals": 0, "late_commands": 0, "largest_heading_error_deg": 3.0,
         "largest_distance_error_mm": 1.0, "s_per_action": 2.0}  # fmt: skip
    b = {**a, "actions": 1, "outside_tolerance": 0, "largest_heading_error_deg": 1.0,
         "largest_distance_error_mm": 4.0, "s_per_action": 5.0}  # fmt: skip
    got = _add(_add({}, a), b)
    assert got["actions"] == 3 and got["outside_tolerance"] == 1 and got["not_moving"] == 2
    assert (got["largest_heading_error_deg"], got["largest_distance_error_mm"]) == (3.0, 4.0)
    assert got["s_per_action"] == 3.0
