"""What learning is for: after 6,000 actions the learned policy beats the random one (the
comparison of ``cnnav compare``, computed with learn(), run_episode() and sequence_table())."""

import pytest

from cnnav.config import load_config
from cnnav.evaluation import PAPER_TABLE2, PAPER_TABLE3
from cnnav.jobs.compare import episode_specs
from cnnav.jobs.learn import learn
from cnnav.jobs.report import sequence_table
from cnnav.jobs.test import run_episode

pytestmark = pytest.mark.slow  # started first (see tests/conftest.py)

#: enough learning for the learned policy to beat the random one on both seeds, in actions and
#: contact events: 6,000 actions with the defaults (the bumper reflex made the random policy
#: better: after 3,000 actions with sigma0 = 1, which used to do it, the learned one needs
#: more actions than random here, 3,497 against 3,051; 4,000 with the defaults beat it by
#: 2 contact events of 486)
SHORT = ["learning.max_actions=6000", "test.max_actions=600"]


@pytest.fixture(scope="module")
def learned_and_random(repo):
    """Two seeds: learn 6,000 actions, then the learned and the random policy on P0-P3."""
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
