"""The test-phase figures read as they should: the Fig. 8 panel has a key of its symbols; the
pattern sequence puts each pattern's weight bars beside its own tile, with a caption."""

from types import SimpleNamespace

import pytest
from importguard import no_pyplot

from cnnav.arena import load_arena
from cnnav.draw.trajectory import panel_figure, pattern_sequence_figure

RUNS = [{"code": c, "start": s, "length": n, "k": k} for c, s, n, k in (
    (4415, 0, 1, [0.1, 0.2, 0.7]), (12703, 1, 3, [0.6, 0.3, 0.1]), (1651, 4, 1, [0.3, 0.3, 0.3]),
    (3279, 5, 2, [0.0, 1.0, 0.0]), (4223, 7, 1, [0.2, 0.5, 0.3]), (1663, 8, 4, [0.9, 0.1, 0.0]),
    (4351, 12, 1, [0.4, 0.4, 0.2]))]


@pytest.fixture(scope="module")
def patterns():
    with no_pyplot():
        fig = pattern_sequence_figure(RUNS)
        fig.draw_without_rendering()  # lays it out
    return fig


def test_each_patterns_bars_are_beside_its_own_tile(patterns):
    cells = [sf for sf in patterns.subfigs if sf.axes]
    assert len(cells) == len(RUNS)
    boxes = []
    for sub, run in zip(cells, RUNS, strict=True):
        tile, bars = sub.axes
        assert [b.get_height() for b in bars.patches] == pytest.approx(run["k"])
        t, b = tile.get_window_extent(), bars.get_window_extent()  # [px]
        assert t.y0 < (b.y0 + b.y1) / 2 < t.y1  # on one line
        boxes.append((t, b))
    for i, (t, b) in enumerate(boxes):
        own = b.x0 - t.x1
        assert own >= 0  # right of its tile
        # nearer its own tile than any other pattern's tile
        for j, (other, _) in enumerate(boxes):
            if j != i:
                gap = min(abs(b.x0 - other.x1), abs(other.x0 - b.x1)) + abs(other.y0 - t.y0)
                assert gap > 1.5 * own


def test_the_pattern_captions_say_which_actions(patterns):
    cells = [sf for sf in patterns.subfigs if sf.axes]
    titles = [sf._suptitle.get_text() for sf in cells]
    assert titles[:2] == ["#1  code 4415", "#2  code 12703"]
    actions = [sf.axes[0].get_xlabel() for sf in cells]
    assert actions[:4] == ["action 0", "actions 1-3", "action 4", "actions 5-6"]
    caption = patterns._suptitle.get_text()
    assert "optomotor" in caption and "phonotaxis" in caption and "steps" not in caption


def test_the_panel_has_a_key_of_start_targets_collisions_and_end():
    arena = load_arena("three_rooms")
    episodes = []
    for pol in ("random", "fixed", "learned"):
        result = SimpleNamespace(spec=SimpleNamespace(policy=pol), actions=3, collisions=1,
                                 finished=True, stop_reason="done", moving=False)
        traj = SimpleNamespace(path=[(1.0, 1.0), (1.2, 1.1), (1.5, 1.3)],
                               collisions=[(1.2, 1.1)], target_path=[])
        episodes.append((result, traj))
    with no_pyplot():
        fig = panel_figure(arena, episodes, "Fig. 8")
    assert len(fig.axes) == 3 and len(fig.legends) == 1
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["start", "target (its number)", "collision (contact event)", "end", "path"]
    key = {h.get_label(): h for h in fig.legends[0].legend_handles}
    drawn = {line.get_marker() for line in fig.axes[0].get_lines()}
    # each key's symbol is one the panels draw
    assert {key["start"].get_marker(), key["collision (contact event)"].get_marker(),
            key["end"].get_marker()} <= drawn
