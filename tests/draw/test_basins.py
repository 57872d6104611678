import numpy as np
from importguard import no_pyplot

from cnnav.draw.basins import plot_basins, plot_fig3
from cnnav.model.basins import BasinsMap


def test_fig3_side_by_side_is_a_png_wider_than_one_map(tmp_path):
    v = np.linspace(-1, 1, 3)
    before = BasinsMap(v, np.array([[1, 2, 3]] * 3, dtype=np.uint16), np.ones((3, 3), bool),
                       False)
    after = BasinsMap(v, np.array([[1, 1, 4]] * 3, dtype=np.uint16), np.ones((3, 3), bool),
                      True)
    with no_pyplot():
        both = plot_fig3(before, after, tmp_path / "fig3.png").read_bytes()
        one = plot_basins(before, tmp_path / "one.png").read_bytes()
    assert both[:8] == one[:8] == b"\x89PNG\r\n\x1a\n"
    assert int.from_bytes(both[16:20], "big") > 1.5 * int.from_bytes(one[16:20], "big")
