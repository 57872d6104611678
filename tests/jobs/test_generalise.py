"""cnnav generalise: Table 4's protocol over generated arenas, its verdicts and summary, its
resume."""

from __future__ import annotations

import json
import os

import pytest

from cnnav.config import ExperimentConfig
from cnnav.errors import CnnavError
from cnnav.jobs.generalise import (
    ArenaRow,
    PolicyCell,
    make_plan,
    run_generalise,
    summarise,
    verdict,
)

pytestmark = pytest.mark.slow  # started first (see tests/conftest.py)

TINY = {"learning": {"max_actions": 400}, "test": {"max_actions": 120, "headings_deg": [0, 180]},
        "ceiling": {"table": None}}


def cell(steps, ci, finished=1.0):
    return PolicyCell(steps, ci, 1.0, 0.5, finished, 3)


def test_verdicts_need_the_intervals_apart():
    assert verdict(cell(100, 10), cell(200, 10)) == "better"
    assert verdict(cell(200, 10), cell(100, 10)) == "worse"
    assert verdict(cell(100, 60), cell(200, 60)) == "level"
    assert verdict(cell(100, None), cell(200, None)) == "level"  # one seed


def test_summary_shares_and_median():
    rows = [ArenaRow(i, "rooms", 3, {"fixed": cell(100, 5), "learned": cell(l, 5),
                                       "ceiling": cell(50, 5)}, l / 100, verdict(cell(l, 5),
                                                                                  cell(100, 5)))
            for i, l in enumerate((50, 80, 100, 120, 200))]
    s = summarise(rows)
    assert s.arenas == 5 and s.better == pytest.approx(0.4) and s.worse == pytest.approx(0.4)
    assert s.median_lf == pytest.approx(1.0) and s.median_lf_lo <= 1.0 <= s.median_lf_hi
    assert s.median_lc == pytest.approx(2.0) and s.finished == {"fixed": 1.0, "learned": 1.0,
                                                                 "ceiling": 1.0}
    assert summarise(rows) == s  # the bootstrap is seeded


def test_bad_plans_are_refused():
    cfg = ExperimentConfig.model_validate(TINY)
    with pytest.raises(CnnavError, match="--family"):
        make_plan(cfg, "nosuch")
    with pytest.raises(CnnavError, match="--arenas: the validation family has 20"):
        make_plan(cfg, "validation", arenas=21)
    with pytest.raises(CnnavError, match="--seeds"):
        make_plan(cfg, "validation", seeds=0)


def test_a_run_tabulates_every_arena_and_resumes_what_is_missing(tmp_path):
    cfg = ExperimentConfig.model_validate(TINY | {"output_dir": str(tmp_path)})
    out = tmp_path / "g"
    path, summary = run_generalise(cfg, family="validation", seeds=2, arenas=2, out=out,
                                   executor="inline", figures=False)
    assert summary.tasks_done == summary.tasks_total == 2 * 3 * 2
    assert [r.arena_seed for r in summary.rows] == [1000, 1001]
    assert sorted(p.name for p in (out / "arenas").iterdir()) == ["1000.yaml", "1001.yaml"]
    row = summary.rows[0]
    for p in ("random", "fixed", "learned"):
        eps = [e for s in (0, 1) for e in json.loads(
            (out / "tasks" / "1000" / f"{p}-seed-{s}.json").read_text())]
        assert len(eps) == 4 and {e["heading_deg"] for e in eps} == {0.0, 180.0}
        per_seed = [sum(e["actions"] for e in eps if e["seed"] == s) / 2 for s in (0, 1)]
        assert row.cells[p].steps == pytest.approx(sum(per_seed) / 2)
    assert row.lf == pytest.approx(row.cells["learned"].steps / row.cells["fixed"].steps)
    text = (out / "table6.md").read_text()
    assert "| 1000 |" in text and "median learned / fixed steps" in text
    # lose one task and resume: only it is computed again, the table is the same
    gone = out / "tasks" / "1001" / "fixed-seed-1.json"
    kept = out / "tasks" / "1000" / "learned-seed-0.json"
    mtime = os.stat(kept).st_mtime_ns
    gone.unlink()
    path2, again = run_generalise(None, resume=out, executor="inline", figures=False)
    assert path2 == out and gone.exists() and os.stat(kept).st_mtime_ns == mtime
    assert again.rows == summary.rows
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "complete" and len(manifest["resumed"]) == 1
