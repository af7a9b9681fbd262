"""DAgger for team training (``train_team(..., dagger_rounds=...)``): the mixture executes what it says, the heuristic
labels the states the learner reached, the aggregated cloning closes the gap there, bad options are named (tiny
layouts, few steps)."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from sb3_colregs import train_team as cli
from sb3_colregs.teams import make_team_env
from sb3_colregs.teams.heuristics import make_heuristic
from sb3_colregs.teams.pool import AdversaryPool
from sb3_colregs.teams.pool_env import PoolOpponentEnv
from sb3_colregs.teams_training import train_team
from sb3_colregs.teams_training.dagger import team_dagger, team_learner
from sb3_colregs.teams_training.demonstrations import collect_team_demonstrations, demo_source
from sb3_colregs.tesac.demonstrations import column_noise_state, pretrain_actor

#: Tiny 2 v 2 area defense (as test_team_demonstrations.py): 3-frame windows, attackers close to the zone.
ENV = dict(window=3, max_vessels=6, attacker_range=(700.0, 800.0), defender_range=(1500.0, 1600.0),
           n_defenders=2, n_attackers=2)
NO_LEARNING = dict(learning_starts=10**6, buffer_size=5000)
POOL = ["direct_rush", "split_rush"]
#: A learner whose every action is known: hard to port at a slow speed (zone_guard never does that for long).
CONSTANT = np.array([-0.6, -0.5], dtype=np.float32)


def _source_env(seed: int) -> PoolOpponentEnv:
    pool = AdversaryPool(None, seed=0)
    for name in POOL:
        pool.add_heuristic(name, "red")
    return PoolOpponentEnv(make_team_env("area_defense", **ENV), demo_source(pool, seed))


def test_mixture_executes_the_drawn_policy_and_the_heuristic_labels_every_state():
    seed, beta, calls = 40, 0.5, []

    def learner(obs):
        calls.append(sorted(obs))
        return {a: CONSTANT.copy() for a in obs}

    cols, log = collect_team_demonstrations([_source_env(7)], "zone_guard", 2, seed, learner=learner,
                                            expert_prob=beta)
    agents = ["defender_0", "defender_1"]
    # The draws, reproduced: one uniform per agent and step, in agent order, from the column's generator.
    rng = np.random.default_rng()
    rng.bit_generator.state = column_noise_state(seed, 0)
    for e, episodes in zip(log, zip(*(col.episodes for col in cols))):
        env = make_team_env("area_defense", opponent=e["opponent"], **ENV)
        obs, _ = env.reset(seed=e["seed"])
        heuristic = make_heuristic("zone_guard")
        heuristic.reset(env.team_view("blue", observations=False), rng)
        for t in range(e["steps"]):
            label = heuristic.act(env.team_view("blue", observations=False), rng)
            expert = {a: rng.random() < beta for a in agents}
            for a, ep in zip(agents, episodes):
                np.testing.assert_allclose(ep.labels[t], label[a], atol=1e-6)
                if expert[a]:
                    assert np.isnan(ep.learner_actions[t]).all()
                    np.testing.assert_array_equal(ep.actions[t], ep.labels[t])
                else:
                    np.testing.assert_array_equal(ep.learner_actions[t], CONSTANT)
                    np.testing.assert_array_equal(ep.actions[t], CONSTANT)
            # Replaying the executed actions in a fresh env reproduces the recorded frames.
            obs, *_ = env.step({a: ep.actions[t] for a, ep in zip(agents, episodes)})
            for a, ep in zip(agents, episodes):
                for k in obs[a]:
                    np.testing.assert_array_equal(ep.frames[k][t], obs[a][k][-1])
    driven = np.concatenate([~np.isnan(ep.learner_actions[:, 0]) for col in cols for ep in col.episodes])
    assert 0 < driven.sum() < len(driven)
    # The learner is asked only at steps where some agent follows it.
    assert len(calls) == sum(np.any([~np.isnan(ep.learner_actions[t, 0]) for ep in eps])
                             for eps in zip(*(col.episodes for col in cols)) for t in range(len(eps[0].actions)))


def test_beta_one_with_a_learner_is_the_plain_demonstration():
    def learner(obs):
        raise AssertionError("β = 1 never asks the learner")

    plain, _ = collect_team_demonstrations([_source_env(3)], "zone_guard", 2, 11)
    mixed, _ = collect_team_demonstrations([_source_env(3)], "zone_guard", 2, 11, learner=learner, expert_prob=1.0)
    for a, b in zip(plain, mixed):
        for x, y in zip(a.episodes, b.episodes):
            np.testing.assert_array_equal(x.actions, y.actions)
            np.testing.assert_array_equal(x.labels, y.labels)
            assert np.isnan(y.learner_actions).all()


def test_expert_prob_below_one_needs_a_learner():
    with pytest.raises(ValueError, match="needs a learner"):
        collect_team_demonstrations([_source_env(3)], "zone_guard", 1, 11, expert_prob=0.5)


def _rudder_gap(model, batch, labels) -> float:
    got, _ = model.predict(batch, deterministic=True)
    return float(np.abs(got[:, 0] - labels[:, 0]).mean())


def test_dagger_clones_the_heuristic_on_the_learner_s_own_states(tmp_path):
    model = train_team("area_defense", tmp_path, 0, POOL, seed=2, env_kwargs=ENV, sac_overrides=NO_LEARNING,
                       verbose=0, demo_heuristic="zone_guard", demo_episodes=3, bc_steps=150)
    demo_rows = model.demo_buffer.size()
    # The states the cloned team reaches on its own (the learner alone, β = 0), labelled by the heuristic: held out
    # from everything the model is trained on (other seeds, other opponent picks).
    cols, _ = collect_team_demonstrations([_source_env(5)], "zone_guard", 2, 777, learner=team_learner(model),
                                          expert_prob=0.0)
    obs, labels = [], []
    for col in cols:
        for ep in col.episodes:
            for (o, *_), label in zip(ep.transitions(), ep.labels):
                obs.append(o)
                labels.append(label)
    batch = {k: np.stack([o[k] for o in obs]) for k in obs[0]}
    labels = np.stack(labels)
    # The control: the same cloning steps as the three rounds, on the demonstrations alone.
    state = copy.deepcopy(model.policy.state_dict())
    optimiser = copy.deepcopy(model.actor.optimizer.state_dict())
    pretrain_actor(model, 3 * 120, batch_size=model.batch_size, loss="mse")
    control = _rudder_gap(model, batch, labels)
    model.policy.load_state_dict(state)
    model.actor.optimizer.load_state_dict(optimiser)
    before = _rudder_gap(model, batch, labels)
    rounds = team_dagger(model, [_source_env(6)], "zone_guard", 3, 1, 5000, bc_steps=120, beta=0.3)
    after = _rudder_gap(model, batch, labels)
    # (Measured: 0.55 before, 0.49 the control, 0.36 after DAgger; seeds 3 and 4 order the same way.)
    assert after < 0.9 * control < before, (before, control, after)
    assert [r.round for r in rounds] == [1, 2, 3]
    assert [r.beta for r in rounds] == pytest.approx([0.3, 0.09, 0.027])
    assert all(0 < r.learner_share <= 1 for r in rounds) and rounds[-1].learner_share > rounds[0].learner_share
    # Every round's labelled rows join the cloning data and the replay buffer.
    added = sum(r.transitions for r in rounds) // 2
    assert model.demo_buffer.size() == demo_rows + added
    assert model.replay_buffer.pos == demo_rows + added


def test_train_team_runs_the_rounds_and_records_them(tmp_path):
    train_team("area_defense", tmp_path, 0, POOL, seed=0, env_kwargs=ENV, sac_overrides=NO_LEARNING, verbose=0,
               demo_heuristic="zone_guard", demo_episodes=2, bc_steps=20, dagger_rounds=2, dagger_episodes=1)
    stats = json.loads((tmp_path / "demonstrations.json").read_text())
    assert [r["round"] for r in stats["dagger"]] == [1, 2]
    assert [r["beta"] for r in stats["dagger"]] == [0.5, 0.25]
    assert all(r["episodes"] == 1 for r in stats["dagger"])
    run = json.loads((tmp_path / "run.json").read_text())
    assert [r["round"] for r in run["demonstrations"]["dagger"]] == [1, 2]


@pytest.mark.parametrize("argv, message", [
    (["--dagger-rounds", "2"], "--dagger-rounds: needs demonstrations"),
    (["--demo-heuristic", "zone_guard", "--demo-episodes", "2", "--dagger-rounds", "2"],
     "--dagger-rounds: needs --bc-steps >= 1"),
    (["--demo-heuristic", "zone_guard", "--demo-episodes", "2", "--bc-steps", "5", "--dagger-rounds", "1",
      "--dagger-beta", "1.0"], "--dagger-beta: must be in [0, 1)"),
    (["--demo-heuristic", "zone_guard", "--demo-episodes", "2", "--bc-steps", "5", "--dagger-episodes", "3"],
     "--dagger-episodes: needs --dagger-rounds >= 1"),
    (["--demo-heuristic", "zone_guard", "--demo-episodes", "2", "--bc-steps", "5", "--dagger-rounds", "-1"],
     "--dagger-rounds: must be an int >= 0"),
])
def test_cli_names_the_bad_dagger_option(tmp_path, capsys, argv, message):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--out", str(tmp_path / "run"), *argv])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_team_dagger_refuses_a_model_without_demonstrations(tmp_path):
    model = train_team("area_defense", tmp_path, 0, POOL, env_kwargs=ENV, sac_overrides=NO_LEARNING, verbose=0)
    with pytest.raises(ValueError, match="seeded with demonstrations"):
        team_dagger(model, [_source_env(1)], "zone_guard", 1, 1, 0, bc_steps=1)
    model.demo_buffer = model.replay_buffer
    with pytest.raises(ValueError, match="heuristic: 'direct_rush' plays the red"):
        team_dagger(model, [_source_env(1)], "direct_rush", 1, 1, 0, bc_steps=1)
    with pytest.raises(ValueError, match="beta must be in"):
        team_dagger(model, [_source_env(1)], "zone_guard", 1, 1, 0, bc_steps=1, beta=1.0)


def test_init_model_carries_the_weights_from_2v2_to_5v5(tmp_path):
    small = train_team("area_defense", tmp_path / "a", 0, POOL, seed=0, env_kwargs=ENV, sac_overrides=NO_LEARNING,
                       verbose=0)
    small.save(tmp_path / "small.zip")
    big_env = {**ENV, "n_defenders": 5, "n_attackers": 5}
    big = train_team("area_defense", tmp_path / "b", 0, POOL, seed=1, env_kwargs=big_env,
                     sac_overrides=NO_LEARNING, verbose=0, init_model=tmp_path / "small.zip")
    assert big.n_envs == 5
    ours, theirs = big.policy.state_dict(), small.policy.state_dict()
    assert ours.keys() == theirs.keys()
    for k in ours:
        np.testing.assert_array_equal(ours[k].numpy(), theirs[k].numpy())
    assert json.loads((tmp_path / "b" / "run.json").read_text())["init_model"] == str(tmp_path / "small.zip")
    # Another observation (a 2-frame window) is refused by name before the run folder is made.
    with pytest.raises(ValueError, match=r"init_model: .* has observation_space"):
        train_team("area_defense", tmp_path / "c", 0, POOL, env_kwargs={**ENV, "window": 2},
                   sac_overrides=NO_LEARNING, verbose=0, init_model=tmp_path / "small.zip")
    assert not (tmp_path / "c").exists()


def test_cli_refuses_a_missing_init_model(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--out", str(tmp_path / "run"), "--init-model", str(tmp_path / "nope.zip")])
    assert exc.value.code == 2
    assert "--init-model: no such file" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
