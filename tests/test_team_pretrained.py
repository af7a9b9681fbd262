"""The shipped 2 v 2 area-defense team checkpoint: its card is consistent, it loads and plays as a team policy."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_colregs.pretrained import available, card, checkpoint_path
from sb3_colregs.teams import make_team_env
from sb3_colregs.teams.metrics import wilson_interval

NAME = "tesac_area_defense_2v2_cpu"

pytestmark = pytest.mark.skipif(NAME not in available(), reason="team checkpoint not shipped")


def test_card_counts_and_intervals_are_consistent():
    c = card(NAME)
    assert c["name"] == NAME and c["preset"] == "cpu" and c["env"] == "ColregsAreaDefense2v2-v0"
    assert c["train_command"].startswith("python -m sb3_colregs.train_team")
    for table in (c["eval_result"], *c["baselines"].values()):
        for res in table.values():
            n = res["n"]
            assert sum(res[o]["k"] for o in ("win", "loss", "draw")) == n == c["eval_episodes"]
            for o in ("win", "loss", "draw"):
                assert res[o]["rate"] == pytest.approx(res[o]["k"] / n)
                assert res[o]["ci95"] == pytest.approx(list(wilson_interval(res[o]["k"], n)))


def test_checkpoint_plays_the_learning_team():
    from sb3_colregs.teams_training import SnapshotPolicy

    c = card(NAME)
    policy = SnapshotPolicy.load(checkpoint_path(NAME))
    env = make_team_env(c["env"], **c["env_kwargs"])
    env.reset(seed=c["eval_seed"])
    rng = np.random.default_rng(0)
    for _ in range(5):
        view = env.team_view(env.learning_team)
        actions = policy.act(view, rng)
        assert set(actions) == set(env.agents)
        assert all(a.shape == (2,) and np.all(np.abs(a) <= 1.0) for a in actions.values())
        env.step(actions)
