"""The shipped area-defense team checkpoints: their cards are consistent, they load and play as team policies, and
the DAgger checkpoint reproduces its card's first evaluation episodes."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_colregs.pretrained import available, card, checkpoint_path
from sb3_colregs.teams import make_team_env
from sb3_colregs.teams.metrics import wilson_interval

NAMES = ["tesac_area_defense_2v2_cpu", "tesac_area_defense_2v2_dagger_cpu", "tesac_area_defense_5v5_dagger_cpu"]
ENVS = {"tesac_area_defense_2v2_cpu": "ColregsAreaDefense2v2-v0",
        "tesac_area_defense_2v2_dagger_cpu": "ColregsAreaDefense2v2-v0",
        "tesac_area_defense_5v5_dagger_cpu": "ColregsAreaDefense-v0"}


def _shipped(name: str) -> object:
    return pytest.param(name, marks=pytest.mark.skipif(name not in available(), reason=f"{name} not shipped"))


@pytest.mark.parametrize("name", [_shipped(n) for n in NAMES])
def test_card_counts_and_intervals_are_consistent(name):
    c = card(name)
    assert c["name"] == name and c["preset"] == "cpu" and c["env"] == ENVS[name]
    assert c["train_command"].startswith("python -m sb3_colregs.train_team")
    for table in (c["eval_result"], *c["baselines"].values()):
        for opponent, res in table.items():
            if opponent == "strategy_degradation":
                continue
            n = res["n"]
            assert sum(res[o]["k"] for o in ("win", "loss", "draw")) == n == c["eval_episodes"]
            for o in ("win", "loss", "draw"):
                assert res[o]["rate"] == pytest.approx(res[o]["k"] / n)
                assert res[o]["ci95"] == pytest.approx(list(wilson_interval(res[o]["k"], n)))
            if "outcomes" in res:
                assert [res["outcomes"].count(o) for o in ("win", "loss", "draw")] == [
                    res[o]["k"] for o in ("win", "loss", "draw")]


@pytest.mark.parametrize("name", [_shipped(n) for n in NAMES])
def test_checkpoint_plays_the_learning_team(name):
    from sb3_colregs.teams_training import SnapshotPolicy

    c = card(name)
    policy = SnapshotPolicy.load(checkpoint_path(name))
    env = make_team_env(c["env"], **c["env_kwargs"])
    env.reset(seed=c["eval_seed"])
    rng = np.random.default_rng(0)
    for _ in range(5):
        view = env.team_view(env.learning_team)
        actions = policy.act(view, rng)
        assert set(actions) == set(env.agents)
        assert all(a.shape == (2,) and np.all(np.abs(a) <= 1.0) for a in actions.values())
        env.step(actions)


@pytest.mark.skipif("tesac_area_defense_2v2_dagger_cpu" not in available(), reason="not shipped")
def test_dagger_checkpoint_reproduces_its_first_evaluation_episode():
    """The card's evaluation is what the zip does: episode 0 against split_rush (a win in the card) and against
    direct_rush replayed with the card's seed give the card's outcomes."""
    from sb3_colregs.teams_training import evaluate_team, learner_policy

    name = "tesac_area_defense_2v2_dagger_cpu"
    c = card(name)
    for opponent in ("split_rush", "direct_rush"):
        got = evaluate_team(learner_policy(str(checkpoint_path(name))), c["env"], [opponent], 1,
                            seed=c["eval_seed"], **c["env_kwargs"])
        assert got[opponent]["outcomes"] == c["eval_result"][opponent]["outcomes"][:1]
