"""Observation perturbation: bounds, statistics, per-frame noise, the FGSM step against a shipped critic, the CLI."""

from __future__ import annotations

import itertools
import math

import gymnasium as gym
import numpy as np
import pytest

import sb3_colregs  # noqa: F401
from sb3_colregs.envs.graph_features import IDX
from sb3_colregs.envs.perturbation import NODE_COLUMNS, ObservationNoise

EPS = 0.05
ACTION = np.array([0.0, 0.2])


def _pair(kind: str, seed: int = 1, **kw) -> tuple[gym.Env, gym.Env]:
    clean = gym.make("ColregsCrossing-v0")
    noisy = ObservationNoise(gym.make("ColregsCrossing-v0"), EPS, kind, **kw)
    return clean, noisy


def _deltas(kind: str, steps: int = 20) -> tuple[list[dict], list[dict]]:
    # The clean twin replays the same episode: the noise has its own child generator, the world's draws are
    # the same with and without it.
    clean, noisy = _pair(kind)
    oc, _ = clean.reset(seed=2)
    on, _ = noisy.reset(seed=2)
    cs, ns = [oc], [on]
    for _ in range(steps):
        cs.append(clean.step(ACTION)[0])
        ns.append(noisy.step(ACTION)[0])
    return cs, ns


@pytest.mark.parametrize("kind", ["uniform", "worst_case"])
def test_bounded_kinds_stay_inside_the_epsilon_ball(kind: str) -> None:
    cs, ns = _deltas(kind)
    for c, n in zip(cs, ns):
        d_nodes, d_ego = n["nodes"] - c["nodes"], n["ego"] - c["ego"]
        assert np.abs(d_ego).max() <= EPS + 1e-6 and np.abs(d_nodes).max() <= EPS + 1e-6
        real = c["mask"] > 0
        flags = [IDX["is_own"], IDX["is_target"]]
        assert np.all(d_nodes[..., flags] == 0) and np.all(d_nodes[~real] == 0)  # flags and padding untouched
        np.testing.assert_array_equal(n["mask"], c["mask"])
        np.testing.assert_array_equal(n["rules"], c["rules"])
        if kind == "worst_case":  # a sign step: every perturbed feature moves by exactly ε
            np.testing.assert_allclose(np.abs(d_nodes[real][:, NODE_COLUMNS]), EPS, rtol=1e-4, atol=1e-6)
            np.testing.assert_allclose(np.abs(d_ego), EPS, rtol=1e-4, atol=1e-6)


def test_gaussian_noise_statistics_and_one_draw_per_frame() -> None:
    cs, ns = _deltas("gaussian", steps=60)
    d = np.concatenate([(n["ego"] - c["ego"])[-1] for c, n in zip(cs, ns)])
    # Mean 0 and σ = ε within 4 standard errors (n = 61 frames × 31 ego features).
    assert abs(d.mean()) < 4 * EPS / math.sqrt(d.size)
    assert d.std() == pytest.approx(EPS, rel=4 / math.sqrt(2 * d.size))
    # A frame keeps its noise while it slides through the window.
    for prev, nxt in itertools.pairwise(ns[1:]):
        np.testing.assert_array_equal(nxt["ego"][:-1], prev["ego"][1:])
        np.testing.assert_array_equal(nxt["nodes"][:-1], prev["nodes"][1:])


def test_fgsm_step_lowers_the_shipped_critic_value() -> None:
    import torch as th

    from sb3_colregs.pretrained import checkpoint_path
    from sb3_colregs.tesac import TESAC
    from sb3_colregs.training.adversary import critic_gradient

    model = TESAC.load(checkpoint_path("tesac_dynamic_cpu"), device="cpu", buffer_size=1)
    grad = critic_gradient(model)
    env = ObservationNoise(gym.make("ColregsDynamic-v0"), 0.01, "worst_case", gradient=grad)
    obs, _ = env.reset(seed=0)
    raw = env.unwrapped._builder._window  # the unperturbed window the wrapper started from
    raw = {k: v.copy() for k, v in raw.items()}

    def q(o: dict) -> float:
        p = model.policy
        x = {k: th.as_tensor(np.asarray(o[k], dtype=np.float32)[None]) for k in p.observation_space.spaces}
        with th.no_grad():
            a = p.actor(x, deterministic=True)
            return float(th.min(th.cat(p.critic(x, a), dim=1)))

    assert q(obs) < q(raw)  # the FGSM step descends the value
    g = grad(raw)
    assert set(g) == {"nodes", "mask", "rules", "ego"} and g["ego"].shape == raw["ego"].shape


def test_the_noise_leaves_the_episode_itself_unchanged() -> None:
    clean, noisy = _pair("gaussian")
    clean.reset(seed=5)
    noisy.reset(seed=5)
    for _ in range(30):
        clean.step(ACTION)
        noisy.step(ACTION)
    a, b = clean.unwrapped, noisy.unwrapped
    np.testing.assert_array_equal(a.world.fleet.get_state(), b.world.fleet.get_state())
    assert a.np_random.bit_generator.state == b.np_random.bit_generator.state


def test_bad_arguments_raise() -> None:
    env = gym.make("ColregsCrossing-v0")
    for kwargs, field in (({"epsilon": -1.0}, "epsilon"), ({"epsilon": 0.1, "kind": "salt"}, "kind"),
                          ({"epsilon": 0.1, "gradient": lambda o: o}, "gradient")):
        with pytest.raises(ValueError, match=field):
            ObservationNoise(env, **kwargs)
    with pytest.raises(ValueError, match="Dict"):
        ObservationNoise(gym.wrappers.FlattenObservation(env), 0.1)


def test_train_flags_reach_the_training_envs() -> None:
    from sb3_colregs.train import parse_args
    from sb3_colregs.training import TrainConfigError
    from sb3_colregs.training.vec_env import make_env

    cfg = parse_args(["--algo", "tesac", "--env", "ColregsCrossing-v0", "--obs-noise", "0.05",
                      "--obs-noise-kind", "uniform"])
    assert (cfg.obs_noise, cfg.obs_noise_kind) == (0.05, "uniform")
    assert parse_args(["--algo", "tesac"]).obs_noise == 0.0
    with pytest.raises(SystemExit):
        parse_args(["--algo", "tesac", "--obs-noise", "-1"])
    with pytest.raises(TrainConfigError, match="obs_noise_kind"):
        type(cfg)(algo="tesac", obs_noise_kind="salt")
    env = make_env("ColregsCrossing-v0", 0, 0, {}, None, False, obs_noise=(0.05, "uniform"))
    layer, found = env, None
    while hasattr(layer, "env"):
        if isinstance(layer, ObservationNoise):
            found = layer
        layer = layer.env
    assert found is not None and (found.epsilon, found.kind) == (0.05, "uniform")


def test_the_fgsm_attacker_can_be_named_on_the_command_line(tmp_path) -> None:
    """``--obs-noise-kind worst_case --obs-noise-model ZIP``: each training env steps ε · sign(g) with g the
    named checkpoint's critic gradient, computed here independently on the same clean window."""
    from stable_baselines3 import SAC

    from sb3_colregs.pretrained import checkpoint_path
    from sb3_colregs.train import parse_args
    from sb3_colregs.training import TrainConfigError
    from sb3_colregs.training.adversary import critic_gradient
    from sb3_colregs.training.vec_env import make_env

    zip_path = str(checkpoint_path("tesac_dynamic_cpu"))
    cfg = parse_args(["--algo", "tesac", "--env", "ColregsDynamic-v0", "--obs-noise", "0.01",
                      "--obs-noise-kind", "worst_case", "--obs-noise-model", zip_path])
    assert str(cfg.obs_noise_model) == zip_path
    with pytest.raises(TrainConfigError, match="obs_noise_model"):
        type(cfg)(algo="tesac", obs_noise=0.01, obs_noise_kind="gaussian", obs_noise_model=zip_path)
    with pytest.raises(TrainConfigError, match="does not exist"):
        type(cfg)(algo="tesac", obs_noise=0.01, obs_noise_kind="worst_case", obs_noise_model=tmp_path / "no.zip")
    env = make_env("ColregsDynamic-v0", 0, 0, {}, None, False, obs_noise=(0.01, "worst_case", zip_path))
    noisy, _ = env.reset(seed=3)
    raw = {k: v.copy() for k, v in env.unwrapped._builder._window.items()}
    g = critic_gradient(SAC.load(zip_path, buffer_size=1, device="cpu"))(raw)
    mask = raw["mask"][..., None] > 0
    moved = noisy["ego"] - raw["ego"]
    np.testing.assert_allclose(moved, 0.01 * np.sign(g["ego"]), atol=1e-6)
    node_step = (noisy["nodes"] - raw["nodes"])[..., NODE_COLUMNS]
    expected = np.where(mask, 0.01 * np.sign(g["nodes"][..., NODE_COLUMNS]), 0.0)
    np.testing.assert_allclose(node_step, expected, atol=1e-6)
