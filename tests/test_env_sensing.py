"""The env options sea_state, latency_s, packet_loss and observation: defaults unchanged, the fused observation."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import sb3_colregs  # noqa: F401  (registers the ids)
from sb3_colregs import _ENVS
from sb3_colregs.envs.graph_features import IDX, POS_SCALE

ACTION = np.array([0.05, 0.2])
FUSED = {"observation": "fused", "sea_state": 2, "latency_s": 0.1, "packet_loss": 0.05}


def _episode(steps: int, seed: int = 3, **kwargs) -> tuple[list[dict], list[float], gym.Env]:
    env = gym.make("ColregsCrossing-v0", **kwargs)
    obs, _ = env.reset(seed=seed)
    out, rewards = [obs], []
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(ACTION)
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return out, rewards, env


def test_default_options_leave_the_env_bit_identical() -> None:
    base, r0, _ = _episode(25)
    same, r1, _ = _episode(25, observation="ground_truth", sea_state=0, latency_s=0.0, packet_loss=0.0,
                           packet_loss_model="bernoulli")
    assert r0 == r1 and len(base) == len(same)
    for a, b in zip(base, same):
        assert a.keys() == b.keys() == {"nodes", "mask", "rules", "ego"}
        for k in a:
            assert np.array_equal(a[k], b[k])


@pytest.mark.parametrize("env_id", sorted(_ENVS))
def test_every_id_takes_the_options(env_id: str) -> None:
    env = gym.make(env_id, **FUSED)
    space = env.observation_space
    assert space["confidence"].shape == space["mask"].shape
    assert space["nodes"].shape == gym.make(env_id).observation_space["nodes"].shape  # same node features
    cfg = env.unwrapped.config
    assert (cfg.sea_state, cfg.latency_s, cfg.packet_loss, cfg.observation) == (2, 0.1, 0.05, "fused")
    assert env.unwrapped.navigation.config.sensing.ais.channel.loss == 0.05


def test_fused_nodes_come_from_confirmed_tracks_near_the_truth() -> None:
    obs, _, env = _episode(40, **FUSED)
    u = env.unwrapped
    world, tr = u.world, u.navigation.tracks
    assert len(tr) >= 1 and u.world.config.sea_state == 2
    rel = world.relative(0)
    real = tr.truth >= 0
    err = np.hypot(*(tr.position[real] - rel.position[tr.truth[real]]).T)
    assert err.max() < 60.0  # σ of the radar at these ranges is 10–50 m, fused with AIS (5 m)
    last = obs[-1]
    in_range = np.hypot(*(tr.position - world.fleet.position[0]).T) <= u.config.sensor_range
    m = 1 + min(int(in_range.sum()), u.config.max_vessels - 1)
    assert last["mask"][-1].sum() == m
    np.testing.assert_array_equal(last["confidence"][-1][m:], 0.0)
    assert last["confidence"][-1][0] == 1.0 and np.all(last["confidence"][-1][1:m] > 0)
    # The nearest node is the nearest track, in the own body frame.
    near = np.argsort(np.hypot(*(tr.position - world.fleet.position[0]).T))[0]
    d = tr.position[near] - world.fleet.position[0]
    c, s = np.cos(world.fleet.heading[0]), np.sin(world.fleet.heading[0])
    node = last["nodes"][-1, 1]
    assert node[IDX["x"]] == pytest.approx((d[0] * c + d[1] * s) / POS_SCALE, abs=1e-5)
    assert node[IDX["y"]] == pytest.approx((d[1] * c - d[0] * s) / POS_SCALE, abs=1e-5)


def test_fused_episode_repeats_with_its_seed() -> None:
    a, ra, _ = _episode(15, **FUSED)
    b, rb, _ = _episode(15, **FUSED)
    assert ra == rb
    assert all(np.array_equal(x[k], y[k]) for x, y in zip(a, b) for k in x)


def test_sensing_info_and_health_drop_when_the_sensors_are_lost() -> None:
    env = gym.make("ColregsCrossing-v0", observation="fused")
    env.reset(seed=4)
    u = env.unwrapped
    for _ in range(5):
        _, _, _, _, info = env.step(ACTION)
    assert set(info["sensing"]) == {"health", "sources", "min_confidence", "n_tracks"}
    assert u.sensing_health() == info["sensing"]["health"] == 1.0
    for s in (u.navigation.sensing.radar, u.navigation.sensing.camera):
        s.inject("loss", time=u.world.time)
    for _ in range(8):
        _, _, _, _, info = env.step(ACTION)
    assert info["sensing"]["sources"]["radar"] == 0.0 and u.sensing_health() == 0.0


def test_ground_truth_info_has_no_sensing_and_full_health() -> None:
    env = gym.make("ColregsCrossing-v0")
    env.reset(seed=0)
    _, _, _, _, info = env.step(ACTION)
    assert "sensing" not in info and env.unwrapped.sensing_health() == 1.0


@pytest.mark.parametrize(("kwargs", "field"), [({"observation": "radar"}, "observation"),
                                               ({"sea_state": 4}, "sea_state"), ({"latency_s": -1.0}, "latency_s"),
                                               ({"packet_loss": 1.0}, "packet_loss"),
                                               ({"packet_loss_model": "x"}, "packet_loss_model"),
                                               ({"observation": "fused", "packet_loss": 0.9,
                                                 "packet_loss_model": "gilbert_elliott", "burst_length": 1.0},
                                                "burst_length")])
def test_bad_options_raise_naming_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        gym.make("ColregsCrossing-v0", **kwargs)


def test_shipped_checkpoint_drives_the_fused_env() -> None:
    from sb3_colregs.control import load_controller
    from sb3_colregs.pretrained import checkpoint_path

    env = gym.make("ColregsDynamic-v0", observation="fused", sea_state=1)
    obs, _ = env.reset(seed=0)
    ctrl = load_controller("tesac", checkpoint_path("tesac_dynamic_cpu"), env)
    ctrl.reset(env)
    for _ in range(4):
        a = ctrl.act(env, obs)
        assert a.shape == (2,) and np.all(np.isfinite(a)) and np.all(np.abs(a) <= 1.0)
        obs, *_ = env.step(a)
    # The model reads the ground-truth keys only: the same action as on the observation without "confidence".
    plain = {k: v for k, v in obs.items() if k != "confidence"}
    np.testing.assert_array_equal(ctrl.act(env, obs), ctrl.model.predict(plain, deterministic=True)[0])


def test_packet_loss_and_latency_reach_the_ais_channel() -> None:
    env = gym.make("ColregsCrossing-v0", observation="fused", packet_loss=0.2, latency_s=0.2)
    env.reset(seed=6)
    ch = env.unwrapped.navigation.sensing.ais.channel
    delays = []
    for _ in range(150):
        env.step(ACTION)
        delays += [m.delivered - m.sent for m in ch.receive(1e9)]  # drain: what the next step would read
    # Binomial tolerance on the empirical loss rate (Bernoulli channel).
    n = ch.sent
    assert n > 40 and abs(ch.lost / n - 0.2) < 4 * (0.2 * 0.8 / n) ** 0.5
    np.testing.assert_allclose(delays, 0.2)


def test_sea_state_scales_the_ekf_radar_noise() -> None:
    from sb3_colregs.envs.nav import NavConfig

    assert NavConfig().navigation().radar_std == 8.0
    assert NavConfig(sea_state=3).navigation().radar_std == pytest.approx(8.0 * 1.5)
    cfg = NavConfig()
    assert NavConfig(sea_state=2).world_config().sea_state == 2 and cfg.world_config() is cfg.world


def test_the_sea_state_is_set_once() -> None:
    from sb3_colregs.envs.nav import NavConfig
    from sb3_colregs.world.world import WorldConfig

    # The world's own field may repeat NavConfig's value, but not contradict it (waves and sensors would differ).
    assert NavConfig(sea_state=2, world=WorldConfig(sea_state=2)).world_config().sea_state == 2
    with pytest.raises(ValueError, match=r"sea_state \(1\) and NavConfig.world.sea_state \(3\) disagree"):
        NavConfig(sea_state=1, world=WorldConfig(sea_state=3))


def test_no_traffic_keeps_the_sensors_healthy() -> None:
    env = gym.make("ColregsStatic-v0", observation="fused", sea_state=1)
    env.reset(seed=0)
    assert env.unwrapped.world.n_targets == 0
    for _ in range(15):
        info = env.step(ACTION)[-1]
    assert info["sensing"]["sources"]["radar"] == 1.0 and env.unwrapped.sensing_health() == 1.0
