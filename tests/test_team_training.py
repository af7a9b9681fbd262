"""Team training with SB3, part 1: replay columns per agent, truncation flags, the env route, the team extractor,
snapshots (tiny layouts, few steps; part 2 in test_team_pool_training.py)."""

from __future__ import annotations

import numpy as np
import torch as th
from stable_baselines3.common.vec_env import VecEnvWrapper

from sb3_colregs.nn.extractor import TEFeaturesExtractor
from sb3_colregs.nn.presets import get_preset
from sb3_colregs.teams import make_team_env
from sb3_colregs.teams.heuristics import DirectRush, Evasive
from sb3_colregs.teams_training import (
    SnapshotPolicy,
    TeamFeaturesExtractor,
    team_sac_kwargs,
    team_vec_env,
)
from sb3_colregs.teams_training.extractor import _merged_space
from sb3_colregs.tesac import TESAC
from sb3_colregs.tesac.buffers import priority_level

#: Tiny 2 v 2 area defense: 3-frame windows, attackers 700–800 m from the zone centre (a breach in ~40 steps).
KW = dict(window=3, max_vessels=6, attacker_range=(700.0, 800.0), defender_range=(1500.0, 1600.0))
SIZES = dict(n_defenders=2, n_attackers=2)
NO_LEARNING = dict(learning_starts=10**6, buffer_size=2000)


class Recorder(VecEnvWrapper):
    """Keeps what SB3 sees (obs before each step, next obs with the terminal one, dones, infos) and checks each
    column against its team env's own observation of that agent."""

    def __init__(self, venv):
        super().__init__(venv)
        self.steps: list[dict] = []
        self.mismatches = 0

    def reset(self):
        self.last = self.venv.reset()
        self._check(self.last)
        return self.last

    def _check(self, obs):
        n = self.venv.n_agents
        for i, env in enumerate(self.venv.team_envs):
            own = env.unwrapped
            if not own.agents:
                continue
            view = own.team_view(own.learning_team).observations
            for j, agent in enumerate(own.possible_agents):
                self.mismatches += any(not np.array_equal(obs[k][i * n + j], view[agent][k]) for k in obs)

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self._check(obs)
        nxt = {k: v.copy() for k, v in obs.items()}
        for i in np.flatnonzero(dones):
            for k in nxt:
                nxt[k][i] = infos[i]["terminal_observation"][k]
        self.steps.append({"obs": {k: v.copy() for k, v in self.last.items()}, "next": nxt, "dones": dones.copy(),
                           "infos": [dict(info) for info in infos]})
        self.last = obs
        return obs, rewards, dones, infos


def test_replay_columns_hold_each_agents_own_windows():
    venv = team_vec_env("area_defense", n_copies=2, seed=0, opponent="direct_rush", **SIZES, **KW)
    rec = Recorder(venv)
    model = TESAC("MultiInputPolicy", rec, seed=0, **team_sac_kwargs("cpu", **NO_LEARNING))
    model.learn(4 * 60)
    buf = model.replay_buffer
    assert buf.n_envs == 4 and rec.mismatches == 0
    t = buf.pos
    assert t == len(rec.steps) == 60
    dones = np.array([s["dones"] for s in rec.steps])
    # Both agents of a copy end together; the two copies end at different steps (so columns end apart).
    ends = [set(np.flatnonzero(dones[:, c]).tolist()) for c in range(4)]
    assert ends[0] == ends[1] and ends[2] == ends[3] and ends[0] and ends[2] and ends[0] != ends[2]
    for c in range(4):
        obs, nxt = buf.windows(np.arange(t), np.full(t, c))
        for k in obs:
            np.testing.assert_array_equal(obs[k], np.stack([s["obs"][k][c] for s in rec.steps]))
            np.testing.assert_array_equal(nxt[k], np.stack([s["next"][k][c] for s in rec.steps]))
        np.testing.assert_array_equal(buf.dones[:t, c], dones[:, c])
        # A new episode starts a new chain in its column only.
        for e in sorted(ends[c]):
            if e + 1 < t:
                assert buf.episode_steps[e + 1, c] == 0 and buf.episode_steps[e, c] > 0
    # Prioritised samples: each window is the env's window of that column and step, never another's.
    sample = buf.sample(128)
    slots, cols = np.divmod(sample.indices, buf.n_envs)
    for k, v in sample.observations.items():
        expected = np.stack([rec.steps[s]["obs"][k][c] for s, c in zip(slots, cols)])
        np.testing.assert_array_equal(v.numpy(), expected)
    # A breach terminates (key event, level 2) in the columns of that copy only.
    e = min(ends[0])
    assert buf.levels[e, 0] == buf.levels[e, 1] == 2
    assert e not in ends[2] and buf.levels[e, 2] < 2


def test_time_limit_is_a_truncation_not_a_key_event():
    venv = team_vec_env("area_defense", 1, seed=0, opponent="hold_course", time_limit=5.0, **SIZES, **KW)
    venv.reset()
    for _ in range(5):
        _, _, dones, infos = venv.step(np.zeros((2, 2), np.float32))
    assert dones.all()
    assert all(info["TimeLimit.truncated"] and info["reason"] == "time_limit" for info in infos)
    assert all(priority_level(info, True) < 2 for info in infos)
    venv = team_vec_env("area_defense", 1, seed=0, opponent="direct_rush", **SIZES, **KW)
    venv.reset()
    dones = np.zeros(2, bool)
    while not dones.any():
        _, _, dones, infos = venv.step(np.zeros((2, 2), np.float32))
    assert infos[0]["reason"] == "zone_breached" and "TimeLimit.truncated" not in infos[0]
    assert priority_level(infos[0], True) == 2


def test_env_method_reaches_every_copy():
    venv = team_vec_env("area_defense", 2, seed=0, **SIZES, **KW)
    assert venv.num_envs == 4 and venv.n_agents == 2 and len(venv.team_envs) == 2
    assert venv.env_method("set_opponent", "evasive") == [None] * 4
    venv.reset()
    assert all(isinstance(env.unwrapped.opponent, Evasive) for env in venv.team_envs)
    assert venv.get_attr("learning_team") == ["blue"] * 4
    venv.env_method("set_opponent", "direct_rush", indices=[2, 3])
    venv.reset()
    kinds = [type(env.unwrapped.opponent) for env in venv.team_envs]
    assert kinds == [Evasive, DirectRush]


def test_team_extractor_is_te_extractor_on_merged_keys():
    obs_of = {}
    for layout in ("keys", "packed"):
        env = make_team_env("area_defense", observation=layout, **SIZES, **KW)
        obs, _ = env.reset(seed=1)
        for _ in range(3):
            obs, *_ = env.step({a: np.array([0.3, 0.5]) for a in env.agents})
        obs_of[layout] = (env.observation_space(env.agents[0]), obs, list(env.agents))
    space, obs, agents = obs_of["keys"]
    kwargs = get_preset("cpu")["features_extractor_kwargs"]
    th.manual_seed(0)
    team = TeamFeaturesExtractor(space, **kwargs)
    plain = TEFeaturesExtractor(_merged_space(space), **kwargs)
    plain.load_state_dict(team.state_dict())
    batch = {k: th.as_tensor(np.stack([obs[a][k] for a in agents])) for k in space.spaces}
    merged = {k: v for k, v in batch.items() if k not in ("kind", "task")}
    merged["nodes"] = th.cat([batch["nodes"], batch["kind"]], -1)
    merged["ego"] = th.cat([batch["ego"], batch["task"]], -1)
    packed_space, packed_obs, _ = obs_of["packed"]
    packed = TeamFeaturesExtractor(packed_space, **kwargs)
    packed.load_state_dict(team.state_dict())
    packed_batch = {k: th.as_tensor(np.stack([packed_obs[a][k] for a in agents])) for k in packed_space.spaces}
    with th.no_grad():
        features = team(batch)
        th.testing.assert_close(features, plain(merged), rtol=0, atol=0)
        # The env's packed layout (same columns, same order) gives the same features with the same weights.
        th.testing.assert_close(packed(packed_batch), features, rtol=0, atol=0)
        # The node kinds reach the features: a teammate seen as an opponent changes them.
        swapped = dict(batch)
        swapped["kind"] = batch["kind"][..., [0, 2, 1, 3, 4, 5]]
        assert not th.allclose(features, team(swapped))


def test_snapshot_member_acts_as_the_saved_models_predict(tmp_path):
    venv = team_vec_env("area_defense", 1, seed=0, **SIZES, **KW)
    model = TESAC("MultiInputPolicy", venv, seed=0, **team_sac_kwargs("cpu", **NO_LEARNING))
    model.save(tmp_path / "snap.zip")
    policy = SnapshotPolicy.load(tmp_path / "snap.zip")
    assert policy.needs_observations
    env = make_team_env("area_defense", opponent=policy, **SIZES, **KW)
    env.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(4):
        view = env.team_view("red")
        assert view.observations is not None and set(view.observations) == set(view.agents)
        batch = {k: np.stack([view.observations[a][k] for a in view.agents]) for k in view.observations[view.agents[0]]}
        expected, _ = model.predict(batch, deterministic=True)  # the in-memory model that was saved
        got = policy.act(view, rng)
        for i, a in enumerate(view.agents):
            np.testing.assert_array_equal(got[a], expected[i].astype(np.float64))
        env.step({a: np.zeros(2) for a in env.agents})
