import struct

import numpy as np

from cnnav.draw.learning import plot_diagnostics, plot_learning, plot_weights
from cnnav.modelfile import ModelFile, PatternEntry, SensingState
from cnnav.recording.curves import Curves
from cnnav.recording.diagnostics import learning_diagnostics


def small_run(n=1200):
    rng = np.random.default_rng(0)
    curves = Curves(step=np.arange(n), code=rng.integers(0, 5, n),
                    new_pattern=np.zeros(n, dtype=bool), k=rng.uniform(0, 1, (n, 3)),
                    rf=rng.normal(size=n), collided=rng.uniform(size=n) < 0.2,
                    new_contact=rng.uniform(size=n) < 0.05,
                    found=(rng.uniform(size=n) < 0.01).astype(np.int64),
                    sigma=np.linspace(1, 0.1, n))
    model = ModelFile(sensing=SensingState(theta=((0.0,) * 10,) * 6),
                      patterns=tuple(PatternEntry(code=c, k=(0.2, 0.3, 0.4), sigma=0.1,
                                                  count=int((curves.code == c).sum()))
                                     for c in range(5)))
    return curves, model


def test_diagnostics_figure_is_a_png_and_joins_the_learning_figures(tmp_path):
    curves, model = small_run()
    d = learning_diagnostics(curves, model)
    data = plot_diagnostics(d, tmp_path / "d.png").read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])
    assert width > 1000 and height > 600  # three panels above two histograms
    # plot_learning adds it to the four learning figures when it has the diagnostics (the
    # four alone, without them: tests/draw/test_common.py)
    # (drawn by two processes, as `cnnav learn` does: weights.png by the forked one, the same
    # bytes as drawn here)
    names = [p.name for p in plot_learning(curves, tmp_path, d, processes=2)]
    assert names[-1] == "diagnostics.png" and len(names) == 5
    assert (tmp_path / "diagnostics.png").read_bytes() == data
    assert (tmp_path / "weights.png").read_bytes() == \
        plot_weights(curves, tmp_path / "w.png").read_bytes()
