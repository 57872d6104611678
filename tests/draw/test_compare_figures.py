"""The compare figures read as they should: log axis for collisions, runs at the action limit
marked, error bars cut at 0 only with a mark, the paper's Table 4 beside ours."""

from types import SimpleNamespace

import numpy as np
import pytest
from importguard import no_pyplot
from matplotlib.collections import LineCollection

from cnnav.draw.compare import headings_figure, metric_figure
from cnnav.evaluation import PAPER_TABLE4, stat
from cnnav.jobs.report import SequenceCell, SequenceRow

CAP = 2000


def cell(values, unfinished=0):
    s = stat(values)
    return SequenceCell(mean=s.mean, std=s.std, ci95=s.ci95, n=s.n, unfinished=unfinished,
                        values=tuple(values), improvement=0.0)


def rows(metric):
    """P0: random's outlier; P1: fixed with two runs at the action limit; learned's CI
    reaching below 0 on P0."""
    if metric == "actions":
        r0 = {"random": cell([400, 900, 1500]), "fixed": cell([250, 300, 280]),
              "learned": cell([20, 30, 600])}
        r1 = {"random": cell([500, 700, 650]), "fixed": cell([CAP, CAP, 900], unfinished=2),
              "learned": cell([300, 320, 310])}
        paper = {"P0": {"random": 587, "fixed": 256, "learned": 146},
                 "P1": {"random": 455, "fixed": 303, "learned": 299}}
    else:
        r0 = {"random": cell([60, 1900, 80]), "fixed": cell([30, 35, 40]),
              "learned": cell([2, 3, 90])}
        r1 = {"random": cell([50, 70, 90]), "fixed": cell([100, 120, 40], unfinished=2),
              "learned": cell([20, 25, 30])}
        paper = {"P0": {"random": 55, "fixed": 35, "learned": 20},
                 "P1": {"random": 93, "fixed": 65, "learned": 32}}
    return {s: SequenceRow(ours=o, paper=paper[s], paper_improvement=None)
            for s, o in (("P0", r0), ("P1", r1))}


@pytest.fixture(scope="module")
def figures():
    with no_pyplot():
        return {m: metric_figure(rows(m), m, 3, CAP) for m in ("actions", "collisions")}


def legend_labels(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def marks(ax, marker):
    """(x, y) of every point drawn with ``marker``."""
    pts = [np.column_stack(line.get_data()) for line in ax.get_lines()
           if line.get_marker() == marker and len(line.get_xdata())]
    return np.vstack(pts) if pts else np.empty((0, 2))


def test_collisions_are_on_a_log_axis_and_actions_on_a_linear_one(figures):
    col, act = figures["collisions"].axes[0], figures["actions"].axes[0]
    assert col.get_yscale() == "symlog" and act.get_yscale() == "linear"
    assert "log scale" in col.get_ylabel()
    # the outlier is inside the axis, and so are the fixed policy's small values, on a decade
    # of their own instead of squashed under 2 % of the height
    lo, hi = col.get_ylim()
    assert lo == 0 and hi > 1900
    frac = col.transScale.transform([[0, 35]])[0, 1] / col.transScale.transform([[0, hi]])[0, 1]
    assert frac > 0.3


def test_runs_at_the_action_limit_are_marked(figures):
    ax = figures["actions"].axes[0]
    capped = marks(ax, "^")
    assert len(capped) == 2 and np.all(capped[:, 1] == CAP)
    assert capped[0, 0] != capped[1, 0]  # side by side, both visible
    assert "run stopped at the action limit (2,000)" in legend_labels(ax)
    assert any(line.get_linestyle() == "--" and set(line.get_ydata()) == {CAP}
               for line in ax.get_lines())
    texts = [t.get_text() for t in ax.texts]
    assert texts == ["2/3\ncapped"]  # one cell has capped runs
    assert [t.get_text() for t in figures["collisions"].axes[0].texts] == ["2/3\ncapped"]
    # the capped cell's bar is hatched, the others are not
    hatched = [p.get_hatch() for p in ax.patches if p.get_hatch()]
    assert hatched == ["//"]


def test_error_bars_are_cut_at_0_only_with_a_mark(figures):
    for metric, fig in figures.items():
        ax = fig.axes[0]
        lows = [seg[:, 1].min() for c in ax.collections if isinstance(c, LineCollection)
                for seg in c.get_segments()]
        assert min(lows) == 0  # the whisker stops at 0 ...
        cut = marks(ax, "v")
        assert len(cut) >= 1 and np.all(cut[:, 1] == 0)  # ... and says so
        assert "95 % CI reaches below 0 (cut)" in legend_labels(ax)
        # learned on P0 (mean - CI < 0) is marked
        learned = rows(metric)["P0"].ours["learned"]
        assert learned.mean - learned.ci95 < 0


def test_the_paper_values_are_drawn(figures):
    ax = figures["actions"].axes[0]
    paper = marks(ax, "D")
    assert sorted(paper[:, 1]) == sorted([587, 256, 146, 455, 303, 299])


@pytest.fixture(scope="module")
def table4():
    rng = np.random.default_rng(0)
    eps = [SimpleNamespace(spec=SimpleNamespace(sequence_name="table4", policy=pol),
                           actions=int(rng.integers(50, 300)), collisions=int(rng.integers(0, 20)),
                           contact_actions=int(rng.integers(0, 40)))
           for pol in ("fixed", "learned") for _ in range(10)]
    with no_pyplot():
        return headings_figure(eps, "table4", "Table 4", PAPER_TABLE4), eps


def test_table4_draws_the_papers_values_beside_ours(table4):
    fig, eps = table4
    steps, collisions, contact = fig.axes
    for ax, key in ((steps, "steps"), (collisions, "collisions")):
        drawn = sorted(y for line in ax.get_lines() if line.get_marker() == "D"
                       for y in line.get_ydata())
        assert drawn == sorted(m for m, _ in PAPER_TABLE4[key].values())
        labels = [t.get_text() for t in ax.get_xticklabels()]
        for pol, (m, sd) in PAPER_TABLE4[key].items():
            ours = [getattr(e, "actions" if key == "steps" else key) for e in eps
                    if e.spec.policy == pol]
            label = next(x for x in labels if x.startswith(pol))
            assert f"paper {m:g} ± {sd:g}" in label
            assert f"ours {np.mean(ours):.1f}" in label
    # the paper has no row of actions in contact
    assert not any(line.get_marker() == "D" for line in contact.get_lines())
    assert "paper" in fig._suptitle.get_text()
