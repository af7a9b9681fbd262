"""Team demonstrations (``train_team(..., demo_heuristic=...)``): the heuristic's actions are the learner's actions,
the buffer holds exactly the heuristic's rollout, cloning moves the actor towards it, bad options are named
(tiny layouts, few steps)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch as th

from sb3_colregs import train_team as cli
from sb3_colregs.navigation.steering import HeadingController
from sb3_colregs.teams import make_team_env
from sb3_colregs.teams.heuristics import make_heuristic, steer
from sb3_colregs.teams.pool import AdversaryPool
from sb3_colregs.teams.pool_env import PoolOpponentEnv
from sb3_colregs.teams_training import team_vec_env, train_team
from sb3_colregs.teams_training.demonstrations import TEAM_DEMO_SEED_OFFSET, collect_team_demonstrations, demo_source
from sb3_colregs.teams_training.recipe import check_demo_options

#: Tiny 2 v 2 area defense (as test_team_training.py): 3-frame windows, attackers close to the zone (short episodes).
KW = dict(window=3, max_vessels=6, attacker_range=(700.0, 800.0), defender_range=(1500.0, 1600.0))
SIZES = dict(n_defenders=2, n_attackers=2)
ENV = {**SIZES, **KW}
NO_LEARNING = dict(learning_starts=10**6, buffer_size=5000)
POOL = ["direct_rush", "split_rush"]


def test_heuristic_actions_are_the_env_actions_round_trip():
    """steer's [rudder / δ_max, speed] is the env's action space: env(action) gives back the commands exactly."""
    env = make_team_env("area_defense", **ENV)
    env.reset(seed=3)
    view = env.team_view("blue")
    rows = env.layout.side_rows("blue")
    venv = team_vec_env("area_defense", 1, **ENV)
    assert np.all(venv.action_space.low == -1) and np.all(venv.action_space.high == 1)
    checked = 0
    for i, r in enumerate(rows):
        p, top = view.params[i], float(view.max_speed[i])
        for speed in np.linspace(p.U_min - 1.0, top + 1.0, 9):
            for heading in np.linspace(-np.pi, np.pi, 7):
                a = steer(view, i, float(heading), float(speed), avoid=False, clearance=None)
                assert a.dtype == np.float32 and a.shape == (2,) and np.all(np.abs(a) <= 1)
                env._command(r, a.astype(np.float64))
                assert env._speed_cmd[r] == pytest.approx(np.clip(speed, p.U_min, top), abs=1e-5)
                rudder = HeadingController(p).rudder(float(heading), float(view.heading[i]), float(view.yaw_rate[i]),
                                                     max(float(view.water_speed[i]), 0.1))
                assert env._rudder_cmd[r] == pytest.approx(np.clip(rudder, -p.delta_max, p.delta_max), abs=1e-6)
                checked += 1
    assert checked == 2 * 9 * 7


def _independent_rollout(entry, rng):
    """The heuristic's episode of a log entry in a fresh env: per agent (obs, action, reward, next_obs, done)."""
    env = make_team_env("area_defense", opponent=entry["opponent"], **ENV)
    obs, _ = env.reset(seed=entry["seed"])
    policy = make_heuristic("zone_guard")
    policy.reset(env.team_view("blue", observations=False), rng)
    out = {a: [] for a in env.possible_agents}
    for t in range(entry["steps"]):
        act = policy.act(env.team_view("blue", observations=False), rng)
        nxt, rew, term, trunc, _ = env.step(act)
        for a in out:
            done = term[a] or trunc[a] or t == entry["steps"] - 1
            out[a].append((obs[a], act[a], rew[a], nxt[a], done))
        obs = nxt
    return out


def test_demonstration_transitions_equal_an_independent_rollout(tmp_path):
    seed, n_episodes = 0, 3
    model = train_team("area_defense", tmp_path, 0, POOL, seed=seed, n_copies=2, env_kwargs=ENV,
                       sac_overrides=NO_LEARNING, verbose=0, demo_heuristic="zone_guard", demo_episodes=n_episodes)
    log = json.loads((tmp_path / "demonstrations.json").read_text())["episode_log"]
    base = seed + TEAM_DEMO_SEED_OFFSET
    order = sorted(range(n_episodes), key=lambda i: i % 2)  # copy 0 runs episodes 0, 2; copy 1 episode 1
    assert [e["seed"] for e in log if not e["fill"]] == [base + i for i in order]
    assert {e["opponent"] for e in log} <= set(POOL)
    buf = model.replay_buffer
    rows = buf.pos
    assert rows == max(sum(e["steps"] for e in log if e["copy"] == c) for c in (0, 1))
    assert any(e["fill"] and e["cut"] for e in log)  # the two copies' episodes differ in length: one is filled up
    for c in (0, 1):
        rng = np.random.default_rng(base + c)
        expected = [[], []]
        for e in (e for e in log if e["copy"] == c):
            ep = _independent_rollout(e, rng)
            for j, agent in enumerate(("defender_0", "defender_1")):
                expected[j] += ep[agent]
        for j in (0, 1):
            col = 2 * c + j
            assert len(expected[j]) == rows
            obs, nxt = buf.windows(np.arange(rows), np.full(rows, col))
            for k in obs:
                np.testing.assert_array_equal(obs[k], np.stack([s[0][k] for s in expected[j]]))
                np.testing.assert_array_equal(nxt[k], np.stack([s[3][k] for s in expected[j]]))
            np.testing.assert_allclose(buf.actions[:rows, col], np.stack([s[1] for s in expected[j]]), atol=1e-6)
            np.testing.assert_allclose(buf.rewards[:rows, col], [s[2] for s in expected[j]], rtol=1e-6)
            np.testing.assert_array_equal(buf.dones[:rows, col], [s[4] for s in expected[j]])
    # The demo buffer (bc_alpha) holds the same transitions; the training pool's picker was not drawn from.
    assert model.demo_buffer.size() == rows and model.demo_buffer.n_envs == 4
    np.testing.assert_array_equal(model.demo_buffer.actions[:rows], buf.actions[:rows])
    # (The manifest is saved after SB3's first reset: one pick per copy.)
    pool = AdversaryPool.load(tmp_path / "pool")
    assert all(m.games == 0 for m in pool.members.values())
    fresh = AdversaryPool(None, seed=seed)
    for name in POOL:
        fresh.add_heuristic(name, "red")
    fresh.pick("red"), fresh.pick("red")
    assert fresh.rng.bit_generator.state == pool.rng.bit_generator.state


def _gap(model, obs, labels):
    with th.no_grad():
        got, _ = model.predict(obs, deterministic=True)
    return float(np.abs(got - labels).mean())


def test_cloning_brings_the_actor_to_the_heuristic_on_held_out_states(tmp_path):
    kw = dict(seed=1, env_kwargs=ENV, sac_overrides=NO_LEARNING, verbose=0, demo_heuristic="zone_guard",
              demo_episodes=4)
    before = train_team("area_defense", tmp_path / "a", 0, POOL, **kw)
    after = train_team("area_defense", tmp_path / "b", 0, POOL, bc_steps=600, critic_warmup=5, **kw)
    # Held out: other reset seeds, other opponent picks.
    pool = AdversaryPool(None, seed=0)
    for name in POOL:
        pool.add_heuristic(name, "red")
    env = PoolOpponentEnv(make_team_env("area_defense", **ENV), demo_source(pool, 99))
    cols, _ = collect_team_demonstrations([env], "zone_guard", 3, seed=12345)
    obs, labels = [], []
    for col in cols:
        for ep in col.episodes:
            for (o, _, _, _, _, _), label in zip(ep.transitions(), ep.labels):
                obs.append(o)
                labels.append(label)
    batch = {k: np.stack([o[k] for o in obs]) for k in obs[0]}
    labels = np.stack(labels)
    gap_before, gap_after = _gap(before, batch, labels), _gap(after, batch, labels)
    assert (tmp_path / "b" / "cloned.zip").is_file()
    assert gap_after < 0.3 * gap_before, (gap_before, gap_after)
    # On its own demonstrations the clone follows the rudder too, not only the near-constant speed command: far
    # closer than the best constant rudder. (On held-out layouts a handful of episodes does not get that far.)
    buf = after.replay_buffer
    rows = buf.pos
    for col in (0, 1):
        windows, _ = buf.windows(np.arange(rows), np.full(rows, col))
        got, _ = after.predict(windows, deterministic=True)
        rudder = buf.actions[:rows, col, 0]
        assert np.abs(got[:, 0] - rudder).mean() < 0.5 * np.abs(rudder - np.median(rudder)).mean()


@pytest.mark.parametrize("argv, message", [
    (["--demo-heuristic", "no_such", "--demo-episodes", "2"], "--demo-heuristic: unknown heuristic 'no_such'"),
    (["--demo-heuristic", "direct_rush", "--demo-episodes", "2"], "--demo-heuristic: 'direct_rush' plays the red"),
    (["--demo-heuristic", "escort_screen", "--demo-episodes", "2"], "--demo-heuristic: 'escort_screen' plays the"),
    (["--bc-steps", "10"], "--bc-steps: needs demonstrations"),
    (["--critic-warmup", "10"], "--critic-warmup: needs demonstrations"),
    (["--bc-alpha", "1.0"], "--bc-alpha: needs demonstrations"),
    (["--demo-heuristic", "zone_guard"], "--demo-heuristic: needs demonstrations"),
    (["--demo-episodes", "2"], "--demo-heuristic: --demo-episodes needs the heuristic"),
    (["--demo-heuristic", "zone_guard", "--demo-episodes", "-1"], "--demo-episodes: must be an int >= 0"),
    (["--demo-heuristic", "zone_guard", "--demo-episodes", "2", "--bc-loss", "l1"], "--bc-loss: must be one of"),
])
def test_cli_names_the_bad_option(tmp_path, capsys, argv, message):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--out", str(tmp_path / "run"), *argv])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_train_team_names_the_bad_option(tmp_path):
    with pytest.raises(ValueError, match=r"^bc_steps: needs demonstrations"):
        train_team("area_defense", tmp_path, 10, POOL, env_kwargs=ENV, bc_steps=5)
    with pytest.raises(ValueError, match=r"^demo_heuristic: 'evasive' plays the red"):
        train_team("area_defense", tmp_path, 10, POOL, env_kwargs=ENV, demo_heuristic="evasive", demo_episodes=1)
    assert not any(tmp_path.iterdir())
    # A red learning team takes a red demonstrator, not a blue one.
    red = {**ENV, "learning_team": "red"}
    check_demo_options("area_defense", red, "direct_rush", 1, 0, 0, None)
    with pytest.raises(ValueError, match=r"^demo_heuristic: 'zone_guard' plays the blue"):
        check_demo_options("area_defense", red, "zone_guard", 1, 0, 0, None)
