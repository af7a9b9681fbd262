"""PettingZoo API, seeding, registration, observations and the SuperSuit → SB3 route of the team envs."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from sb3_colregs.colregs import Encounter
from sb3_colregs.teams import (
    DEFAULT_SIZES,
    KINDS,
    TASK_FEATURES,
    TASKS,
    TEAM_ENV_IDS,
    ColregsTeamEnv,
    heuristics_for,
    layout_from_ships,
    make_heuristic,
    make_team_env,
    split_observation,
)
from sb3_colregs.world.spec import TargetSpec

SHORT = {"time_limit": 40.0, "window": 2}
C = 3000.0


@pytest.mark.parametrize("task", TASKS)
def test_parallel_api_test_passes_with_the_paper_sizes(task):
    env = make_team_env(task, **SHORT)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parallel_api_test(env, num_cycles=60)
    assert not [str(w.message) for w in caught if "pettingzoo" in str(w.filename)]
    blue, red = DEFAULT_SIZES[task]
    assert len(env.possible_agents) == blue
    assert len(env.side_agents["red"]) == red


@pytest.mark.parametrize("task", TASKS)
def test_parallel_seed_test_passes(task):
    parallel_seed_test(lambda: make_team_env(task, n_neutrals=1, time_limit=25.0, window=2), num_cycles=30)


def _rollout(env, seed, steps=25):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    policy = make_heuristic(heuristics_for(env.task, env.learning_team)[0])
    for _ in range(steps):
        if not env.agents:
            break
        obs, rew, *_ = env.step(policy.act(env.team_view(env.learning_team), np.random.default_rng(0)))
        out.append((obs, rew))
    return out, env.world.trajectory().position


@pytest.mark.parametrize("task", TASKS)
def test_same_seed_same_episode_other_seed_other_layout(task):
    a, pa = _rollout(make_team_env(task, opponent="evasive", **SHORT), seed=3)
    b, pb = _rollout(make_team_env(task, opponent="evasive", **SHORT), seed=3)
    np.testing.assert_array_equal(pa, pb)  # bit for bit, the feints' draws included
    for x, y in zip(a[1:], b[1:]):
        assert x[1] == y[1]
        for agent in x[0]:
            for key in x[0][agent]:
                np.testing.assert_array_equal(x[0][agent][key], y[0][agent][key])
    _, pc = _rollout(make_team_env(task, opponent="evasive", **SHORT), seed=4, steps=1)
    assert not np.allclose(pa[0], pc[0])


def test_sizes_registered_ids_and_learning_side():
    env = make_team_env("area_defense", n_defenders=2, n_attackers=3, **SHORT)
    assert env.possible_agents == ["defender_0", "defender_1"]
    assert env.side_agents["red"] == ("attacker_0", "attacker_1", "attacker_2")
    env = make_team_env("pursuit_evasion", learning_team="evaders", **SHORT)
    assert env.possible_agents == ["evader_0", "evader_1"] and env.learning_team == "red"
    assert env.opponent.name == "intercept"
    for env_id, (task, _preset) in TEAM_ENV_IDS.items():
        env = make_team_env(env_id, **SHORT)
        assert env.task == task
        sizes = (env.params.n_blue, env.params.n_red)
        assert sizes == ((2, 2) if "2v2" in env_id else DEFAULT_SIZES[task])
    obs, _infos = make_team_env("ColregsAreaDefense2v2-v0", **SHORT).reset(seed=0)
    assert set(obs) == {"defender_0", "defender_1"}


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"n_defenders": 0}, "n_blue"), ({"capture_radius": -1.0}, "capture_radius"), ({"speed": 3}, "speed"),
    ({"learning_team": "green"}, "learning_team"), ({"opponent": "zone_guard"}, "opponent"),
    ({"blue_speed": 50.0}, "blue_speed"), ({"area_size": 2000.0}, "area_size"),
])
def test_bad_options_raise_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        make_team_env("escort" if "opponent" in kwargs else "area_defense", **kwargs)


def test_unknown_task_raises():
    with pytest.raises(ValueError, match="task"):
        make_team_env("capture_the_flag")


def test_every_side_of_every_task_has_three_heuristics():
    for task in TASKS:
        for side in ("blue", "red"):
            assert len(heuristics_for(task, side)) - 1 >= 3  # hold_course aside


@pytest.mark.parametrize("layout_kind", ["packed", "keys"])
def test_observation_kinds_rules_and_task_features_on_a_constructed_layout(layout_kind):
    # Defender heading east at the origin of the picture; the zone 1000 m south of it (on its starboard beam);
    # a neutral head-on 2 km ahead, an attacker 1.5 km ahead, a second defender 500 m astern.
    neutral = TargetSpec(name="n0", vessel_class="viknes830", north=C + 10.0, east=C + 2000.0, course=-math.pi / 2,
                         speed=5.0)
    layout = layout_from_ships("area_defense", blue=[(C, C, math.pi / 2, 5.0), (C, C - 500.0, math.pi / 2, 5.0)],
                               red=[(C - 10.0, C + 1500.0, -math.pi / 2, 5.0)], neutrals=[neutral],
                               zone=((C - 1000.0, C), 300.0))
    env = make_team_env("area_defense", layout=layout, opponent="hold_course", time_limit=100.0, window=3,
                        observation=layout_kind)
    obs, _ = env.reset(seed=0)
    raw = obs["defender_0"]
    assert set(raw) == ({"nodes", "mask", "rules", "ego"} | ({"kind", "task"} if layout_kind == "keys" else set()))
    o = split_observation(raw)
    assert o["kind"].shape == (3, env.config.max_vessels, len(KINDS))
    assert o["nodes"].shape == (3, env.config.max_vessels, 10)
    assert o["ego"].shape == (3, env._template.ego_dim)
    if layout_kind == "packed":
        assert raw["nodes"].shape[-1] == 10 + len(KINDS) and raw["ego"].shape[-1] == env._template.ego_dim + 18
    kind = o["kind"][-1]
    # Nodes nearest first: self, teammate (500 m), opponent (1500 m), neutral (2000 m).
    assert o["mask"][-1].tolist()[:5] == [1, 1, 1, 1, 0]
    expected = ["self", "teammate", "opponent", "neutral"]
    for row, name in enumerate(expected):
        assert kind[row, :5].tolist() == [float(k == name) for k in KINDS[:5]]
    assert not kind[:, 5].any()
    task = dict(zip(TASK_FEATURES, o["task"][-1].tolist()))
    # Zone 1000 m south of a ship heading east: 0 ahead, 1 km to starboard; edge 0.7 km away.
    assert task["zone_x"] == pytest.approx(0.0, abs=1e-6)
    assert task["zone_y"] == pytest.approx(1.0, abs=1e-6)
    assert task["zone_radius"] == pytest.approx(0.3)
    assert task["zone_edge"] == pytest.approx(0.7)
    assert (task["is_blue"], task["active"], task["team_active"], task["opponents_active"]) == (1, 1, 1, 1)
    assert task["escorted_x"] == task["escape_radius"] == 0.0
    go = np.array([0.0, 2 * 5.0 / 8.0 - 1.0], dtype=np.float32)
    for _ in range(3):
        obs, *_ = env.step({"defender_0": go, "defender_1": go})
    rules = split_observation(obs["defender_0"])["rules"][-1]
    # Head-on with the neutral (Rule 14): its row holds the role; the head-on attacker's row holds none.
    assert rules[3].tolist() == [float(c == Encounter.HEAD_ON) for c in range(6)]
    assert not rules[2].any() and not rules[1].any()


def test_supersuit_vector_env_is_accepted_by_sb3():
    ss = pytest.importorskip("supersuit")
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import VecEnv

    from sb3_colregs.teams.vector import sb3_team_vec_env

    env = make_team_env("area_defense", n_defenders=2, n_attackers=2, n_neutrals=1, time_limit=12.0, window=2)
    # SuperSuit's own route steps fine, but an SB3 algorithm built with seed= fails on it (ConcatVecEnv.seed).
    plain = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(env), 1, num_cpus=0,
                                  base_class="stable_baselines3")
    assert isinstance(plain, VecEnv)
    with pytest.raises(AttributeError, match="seed"):
        plain.seed(0)
    venv = sb3_team_vec_env(env)
    assert isinstance(venv, VecEnv)
    assert venv.num_envs == 2  # one column per agent: parameter sharing
    assert venv.observation_space == env.observation_space("defender_0")
    venv.seed(5)
    obs = venv.reset()
    ref, _ = make_team_env("area_defense", n_defenders=2, n_attackers=2, n_neutrals=1, time_limit=12.0,
                           window=2).reset(seed=5)
    np.testing.assert_array_equal(obs["nodes"][1], ref["defender_1"]["nodes"])  # the seed reached the env
    done_seen = False
    for _ in range(13):
        obs, rew, done, info = venv.step(np.zeros((2, 2), dtype=np.float32))
        assert rew.shape == (2,) and np.all(np.isfinite(rew))
        if done.any():
            done_seen = True
            assert done.all()
            assert {i["outcome"] for i in info} == {"draw"}
            assert "terminal_observation" in info[0]
    assert done_seen
    model = SAC("MultiInputPolicy", venv, learning_starts=4, batch_size=4, buffer_size=64, train_freq=1,
                policy_kwargs={"net_arch": [8]}, seed=0, device="cpu")
    model.learn(total_timesteps=8)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (2, 2)
    with pytest.raises(ValueError, match="n_copies"):
        sb3_team_vec_env(env, n_copies=0)


def test_a_policy_with_observations_gets_them_in_its_view():
    class Snapshot:
        needs_observations = True

        def __init__(self):
            self.seen = []

        def act(self, view, rng):
            self.seen.append(view.observations)
            return {a: np.zeros(2, dtype=np.float32) for a in view.agents}

    opp = Snapshot()
    env = make_team_env("pursuit_evasion", opponent=opp, **SHORT)
    assert isinstance(env, ColregsTeamEnv)
    obs, _ = env.reset(seed=0)
    env.step({a: np.zeros(2, dtype=np.float32) for a in env.agents})
    seen = opp.seen[0]
    assert set(seen) == {"evader_0", "evader_1"}
    assert set(seen["evader_0"]) == set(obs["pursuer_0"])
    assert split_observation(seen["evader_0"])["task"][-1, TASK_FEATURES.index("is_blue")] == 0.0
    # Heuristics read the ground truth only.
    env = make_team_env("pursuit_evasion", opponent="evasive", **SHORT)
    env.reset(seed=0)
    assert env.team_view("red").observations is None


def test_both_layouts_hold_the_same_numbers_and_te_sac_reads_the_packed_kinds():
    th = pytest.importorskip("torch")
    from sb3_colregs.nn import TEFeaturesExtractor
    from sb3_colregs.nn.presets import get_preset

    packed = make_team_env("escort", n_escorts=2, n_attackers=2, window=2, time_limit=30.0)
    keys = make_team_env("escort", n_escorts=2, n_attackers=2, window=2, time_limit=30.0, observation="keys")
    a, _ = packed.reset(seed=7)
    b, _ = keys.reset(seed=7)
    for part, value in split_observation(a["escort_0"]).items():
        np.testing.assert_array_equal(value, b["escort_0"][part])
    kwargs = get_preset("cpu")["features_extractor_kwargs"]
    extractor = TEFeaturesExtractor(packed.observation_space("escort_0"), **kwargs)
    batch = {k: th.as_tensor(v[None]) for k, v in a["escort_0"].items()}
    with th.no_grad():
        out = extractor(batch)
        flipped = {k: v.clone() for k, v in batch.items()}
        flipped["nodes"][..., 1:, 10:15] = flipped["nodes"][..., 1:, 10:15].flip(-1)  # other kinds
        out2 = extractor(flipped)
    assert out.shape == (1, kwargs["features_dim"])
    assert not th.allclose(out, out2)  # the network sees who is a teammate, an opponent or a neutral
