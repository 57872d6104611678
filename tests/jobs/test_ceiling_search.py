"""The ceiling search (cnnav ceiling): its episodes are the policy's, it is reproducible,
its files are what --model and ceiling.table take."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from cnnav.cli import app
from cnnav.config import ExperimentConfig
from cnnav.jobs.ceiling import protocol, score_task, search_ceiling, table_of
from cnnav.model.ceiling import n_contexts
from cnnav.modelfile import load_ceiling

pytestmark = pytest.mark.slow  # started first (see tests/conftest.py)

#: a search of two generations of four candidates on one seed, short episodes
TINY = {"ceiling": {"generations": 2, "popsize": 4, "search_seeds": 1, "select_seeds": 1,
                    "max_actions": 80}, "test": {"max_actions": 80}}


def test_a_table_of_the_fixed_weights_drives_the_fixed_policys_episodes():
    cfg = ExperimentConfig.model_validate({"test": {"max_actions": 120}})
    f = cfg.behaviours.fixed
    n = n_contexts(cfg.ceiling.front_m, cfg.ceiling.phase_deg)
    fixed_table = table_of(np.tile([f.k_o, f.k_a, f.k_p], n), cfg, cfg.arena)
    proto = protocol(cfg)
    assert [name for name, _, _ in proto.episodes] == ["P0", "P1", "P2", "P3"]
    # the same generator draws (both create every pattern's entry): the same episodes
    assert score_task(cfg, proto, fixed_table, 100) == score_task(cfg, proto, None, 100)
    # and another table drives other ones
    other = table_of(np.tile([0.0, 0.1, 0.9], n), cfg, cfg.arena)
    assert score_task(cfg, proto, other, 100) != score_task(cfg, proto, None, 100)
    heads = protocol(cfg, "headings")
    assert [h for _, _, h in heads.episodes] == list(cfg.test.headings_deg)


def test_the_search_is_reproducible_and_its_table_is_a_ceiling_file(tmp_path):
    cfg = ExperimentConfig.model_validate(TINY)
    a = search_ceiling(cfg, protocol(cfg), executor="inline")
    b = search_ceiling(cfg, protocol(cfg), executor="inline")
    assert a.table == b.table and a.history == b.history
    assert len(a.history) == 2 and a.evaluations == 2 * 4 * 1
    assert a.table.search["search_seeds"] == [100] and a.table.search["select_seeds"] == [100]
    k = np.array(a.table.k)
    assert k.shape == (9, 3) and k.min() >= 0 and k.max() <= 1
    # its selection score is the mean over the protocol's episodes on the selection seed
    eps = score_task(cfg, protocol(cfg), a.table, 100)
    assert a.select_score == pytest.approx(np.mean([x for x, _, _ in eps]))
    other = search_ceiling(cfg.model_copy(update={"ceiling": cfg.ceiling.model_copy(
        update={"seed": 101})}), protocol(cfg), executor="inline")
    assert other.table != a.table  # another seed, another search


def test_cnnav_ceiling_writes_a_table_that_test_takes(tmp_path):
    runner = CliRunner()
    sets = [a for k, v in (("ceiling.generations", 1), ("ceiling.popsize", 4),
                           ("ceiling.search_seeds", 1), ("ceiling.select_seeds", 1),
                           ("ceiling.max_actions", 40), ("test.max_actions", 40))
            for a in ("--set", f"{k}={v}")]
    out = tmp_path / "ceil"
    r = runner.invoke(app, ["ceiling", "--out", str(out), "--executor", "inline",
                            "--no-figures", *sets])
    assert r.exit_code == 0, r.output
    assert "ceiling done: mean actions" in r.output
    t = load_ceiling(out / "ceiling.json")
    assert json.loads((out / "manifest.json").read_text())["status"] == "complete"
    assert "| context | k_o | k_a | k_p |" in (out / "ceiling.md").read_text()
    r = runner.invoke(app, ["test", "--policy", "ceiling", "--model", str(out / "ceiling.json"),
                            "--out", str(tmp_path / "t"), *sets])
    assert r.exit_code == 0, r.output
    res = json.loads((tmp_path / "t" / "result.json").read_text())
    assert res["policy"] == "ceiling" and res["model"] == str(out / "ceiling.json")
    cfg40 = ExperimentConfig.model_validate({"test": {"max_actions": 40}})
    spec_eps = score_task(cfg40, protocol(cfg40), t, 0)
    assert res["actions"] == spec_eps[0][0]  # P0, seed 0: the same episode
    r = runner.invoke(app, ["ceiling", "--protocol", "spiral", "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "--protocol" in r.output and not (tmp_path / "x").exists()
