"""What learning is for: after 3,000 actions the learned policy beats the random one (the
comparison of ``cnnav compare``, computed with learn(), run_episode() and sequence_table())."""

import pytest

from cnnav.config import load_config
from cnnav.evaluation import PAPER_TABLE2, PAPER_TABLE3
from cnnav.jobs.compare import episode_specs
from cnnav.jobs.learn import learn
from cnnav.jobs.report import sequence_table
from cnnav.jobs.test import run_episode

pytestmark = pytest.mark.slow  # started first (see tests/conftest.py)

#: enough learning for the learned policy to beat the random one: with SPEC's exploration
#: sigma0 = 1, 3,000 actions do it on both seeds. With the default sigma0 = 0.3 the learned
#: policy passes random later (after 3,000-8,000 actions it still needs more actions than
#: random here; at 15,000 it beats random on every sequence: docs/reproduction.md), too slow
#: for this suite
SHORT = ["learning.max_actions=3000", "test.max_actions=600", "learning.sigma0=1.0"]


@pytest.fixture(scope="module")
def learned_and_random(repo):
    """Two seeds: learn 3,000 actions, then the learned and the random policy on P0-P3."""
    episodes = []
    for seed in (0, 1):
        c = load_config(repo / "configs" / "default.yaml", [*SHORT, f"seed={seed}"])
        model = learn(c).model
        for spec in episode_specs(c, seed, "in memory", ("random", "learned")):
            if spec.sequence_name in c.test.sequences:
                episodes.append(run_episode(c, spec, model=model)[0])
    return c, episodes


def test_learned_beats_random(learned_and_random):
    c, episodes = learned_and_random
    for metric, paper in (("actions", PAPER_TABLE2), ("collisions", PAPER_TABLE3)):
        rows = sequence_table(episodes, list(c.test.sequences), metric, paper)
        assert all(r.ours["learned"].n == 2 for r in rows.values())
        learned = sum(r.ours["learned"].mean for r in rows.values())
        rnd = sum(r.ours["random"].mean for r in rows.values())
        assert learned < rnd, (metric, learned, rnd)
