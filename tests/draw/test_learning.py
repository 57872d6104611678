import struct

import numpy as np
from importguard import no_pyplot

import cnnav.draw.learning as learning
from cnnav.draw.learning import LEARN_FIGURES, plot_diagnostics, plot_learning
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
    with no_pyplot():
        data = plot_diagnostics(d, tmp_path / "d.png").read_bytes()
        # plot_learning adds it to the four learning figures when it has the diagnostics
        # (drawn by two processes, as `cnnav learn` does: diagnostics.png by the forked one,
        # the same bytes as drawn here)
        names = [p.name for p in plot_learning(curves, tmp_path, d, processes=2)]
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])
    assert width > 1000 and height > 600  # three panels above two histograms
    assert names[-1] == "diagnostics.png" and len(names) == 5
    assert (tmp_path / "diagnostics.png").read_bytes() == data
    assert all((tmp_path / n).read_bytes()[:8] == data[:8] for n in names)


def test_the_learning_figures_are_four_without_diagnostics_five_with(tmp_path, monkeypatch):
    """Which files plot_learning draws, in LEARN_FIGURES order (their drawing: above)."""
    drawn = []
    monkeypatch.setattr(learning, "draw_shared",
                        lambda tasks, processes: drawn.append(processes) or [p for p, _ in tasks])
    curves, model = small_run(50)
    four = [p.name for p in plot_learning(curves, tmp_path)]
    assert four == [n for n in LEARN_FIGURES if n != "diagnostics.png"] and len(four) == 4
    five = [p.name for p in plot_learning(curves, tmp_path, learning_diagnostics(curves, model),
                                          processes=2)]
    assert five == list(LEARN_FIGURES) and drawn == [1, 2]
    assert plot_learning(small_run(0)[0], tmp_path) == []  # no actions, no figures
