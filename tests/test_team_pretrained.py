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


GOLDEN = [("tesac_area_defense_2v2_dagger_cpu", ("split_rush", "direct_rush")),
          ("tesac_area_defense_5v5_dagger_cpu", ("split_rush",))]


@pytest.mark.parametrize("name,opponents", [pytest.param(n, o, marks=_shipped(n).marks) for n, o in GOLDEN])
def test_dagger_checkpoint_reproduces_its_first_evaluation_episode(name, opponents):
    """The card's evaluation is what the zip does: episode 0 against each opponent replayed with the card's seed
    gives the card's outcome (a win against split_rush for both; direct_rush too for 2 v 2)."""
    from sb3_colregs.teams_training import evaluate_team, learner_policy

    c = card(name)
    for opponent in opponents:
        got = evaluate_team(learner_policy(str(checkpoint_path(name))), c["env"], [opponent], 1,
                            seed=c["eval_seed"], **c["env_kwargs"])
        assert got[opponent]["outcomes"] == c["eval_result"][opponent]["outcomes"][:1]


def test_5v5_card_beats_random_and_its_zero_shot_start():
    """What the 5 v 5 card claims, from its own episode lists: the DAgger team wins more held-out episodes than
    random actions (with disjoint Wilson intervals over all 40) and than the 2 v 2 model it started from."""
    name = "tesac_area_defense_5v5_dagger_cpu"
    if name not in available():
        pytest.skip("not shipped")
    c = card(name)
    opponents = ["direct_rush", "split_rush", "evasive", "gap_runner"]

    def wins(table):
        return sum(table[o]["outcomes"].count("win") for o in opponents)

    n = 4 * c["eval_episodes"]
    ours, rnd = wins(c["eval_result"]), wins(c["baselines"]["random"])
    assert wilson_interval(ours, n)[0] > wilson_interval(rnd, n)[1]
    assert ours > wins(c["init_model_zero_shot"]["eval_result"])
    assert c["init_model"] == "tesac_area_defense_2v2_dagger_cpu"
