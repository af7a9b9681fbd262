"""Tests of the TE-SAC features extractor (sb3_colregs.nn)."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import SAC
from torch.nn import functional as F

from sb3_colregs.envs.graph_features import IDX, N_NODE_FEATURES, edge_features
from sb3_colregs.envs.observation import ObservationBuilder
from sb3_colregs.nn import (
    TEFeaturesExtractor,
    TransformerTemporalEncoder,
    edge_features_torch,
    get_preset,
    sac_kwargs,
    sinusoidal_encoding,
)
from sb3_colregs.nn.gat import EdgeGATLayer

K, N, R, F_EGO = 3, 5, 6, 7
SMALL = dict(
    features_dim=16, gat_hidden=16, gat_heads=2, gat_out=16, d_model=16, n_layers=2, ffn=32, n_heads=4,
    rule_dim=8, ego_dim=8,
)  # fmt: skip
VARIANTS = {
    "transformer": dict(encoder="transformer"),
    "lstm": dict(encoder="lstm"),
    "gru": dict(encoder="gru"),
    "mlp": dict(encoder="mlp"),
    "nognn": dict(encoder="transformer", use_gnn=False),
    "nognn_meanmax": dict(encoder="transformer", use_gnn=False, nognn_aggregation="meanmax"),
}
GNN_VARIANTS = ["transformer", "lstm", "gru", "mlp"]


@pytest.fixture(autouse=True, scope="module")
def _one_torch_thread() -> object:
    """Tiny tensors: intra-op threads only add synchronisation (12x slower on a busy 2-core box)."""
    previous = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(previous)


def make_space(k: int = K, n: int = N, r: int = R, f_ego: int = F_EGO) -> spaces.Dict:
    return spaces.Dict(
        {
            "nodes": spaces.Box(-np.inf, np.inf, (k, n, N_NODE_FEATURES), np.float32),
            "mask": spaces.Box(0.0, 1.0, (k, n), np.float32),
            "rules": spaces.Box(0.0, 1.0, (k, n, r), np.float32),
            "ego": spaces.Box(-np.inf, np.inf, (k, f_ego), np.float32),
        }
    )


def random_frames(rng: np.random.Generator, k: int, n: int, n_real: int) -> dict[str, np.ndarray]:
    """One windowed observation with the contract's layout: n_real real vessels, the rest padded (zeros)."""
    nodes = np.zeros((k, n, N_NODE_FEATURES), np.float32)
    psi = rng.uniform(-np.pi, np.pi, (k, n))
    nodes[..., IDX["x"]] = rng.normal(0, 2, (k, n))
    nodes[..., IDX["y"]] = rng.normal(0, 2, (k, n))
    nodes[..., IDX["vx"]] = rng.normal(0, 0.5, (k, n))
    nodes[..., IDX["vy"]] = rng.normal(0, 0.5, (k, n))
    nodes[..., IDX["cos_psi"]] = np.cos(psi)
    nodes[..., IDX["sin_psi"]] = np.sin(psi)
    nodes[..., IDX["speed"]] = np.hypot(nodes[..., IDX["vx"]], nodes[..., IDX["vy"]])
    nodes[..., IDX["is_target"]] = 1.0
    nodes[..., IDX["length"]] = rng.uniform(0.1, 3.0, (k, n))
    nodes[:, 0, [IDX["x"], IDX["y"], IDX["vy"], IDX["sin_psi"], IDX["is_target"]]] = 0.0
    nodes[:, 0, [IDX["cos_psi"], IDX["is_own"]]] = 1.0
    mask = np.zeros((k, n), np.float32)
    mask[:, :n_real] = 1.0
    rules = np.zeros((k, n, R), np.float32)
    codes = rng.integers(0, R, (k, n))
    rules[np.arange(k)[:, None], np.arange(n)[None, :], codes] = 1.0
    rules[:, 0] = 0.0
    rules[:, n_real:] = 0.0
    nodes[:, n_real:] = 0.0
    ego = rng.normal(0, 1, (k, F_EGO)).astype(np.float32)
    return {"nodes": nodes, "mask": mask, "rules": rules, "ego": ego}


def batch(rng: np.random.Generator, b: int, n: int = N, n_real: int | None = None) -> dict[str, th.Tensor]:
    obs = [
        random_frames(rng, K, n, n_real if n_real is not None else int(rng.integers(1, n + 1)))
        for _ in range(b)
    ]
    return {key: th.as_tensor(np.stack([o[key] for o in obs])) for key in obs[0]}


def build(variant: str, n: int = N, seed: int = 0, **kwargs: object) -> TEFeaturesExtractor:
    th.manual_seed(seed)
    ext = TEFeaturesExtractor(make_space(n=n), **{**SMALL, **VARIANTS[variant], **kwargs})
    return ext.eval()


# ---------------------------------------------------------------- edge features


def test_edge_features_hand_computed() -> None:
    """Head-on pair: OS at origin heading north; target 1 km ahead, heading south at 10 m/s."""
    nodes = np.zeros((2, N_NODE_FEATURES), np.float32)
    nodes[0, IDX["cos_psi"]] = 1.0
    nodes[1, [IDX["x"], IDX["vx"], IDX["cos_psi"]]] = [1.0, -1.0, -1.0]
    e = edge_features_torch(th.as_tensor(nodes), th.ones(2)).numpy()
    # d 1 km, dead ahead, |v_rel| 10 m/s, opposite heading, DCPA 0, TCPA 1000 m / 10 m/s = 100 s → /600.
    np.testing.assert_allclose(e[0, 1], [1.0, 1.0, 0.0, 1.0, -1.0, 0.0, 0.0, 100 / 600], atol=1e-7)
    # From the target (heading south) the OS is also dead ahead.
    np.testing.assert_allclose(e[1, 0], [1.0, 1.0, 0.0, 1.0, -1.0, 0.0, 0.0, 100 / 600], atol=1e-7)
    assert np.all(e[[0, 1], [0, 1]] == 0.0)


def test_edge_features_match_numpy() -> None:
    rng = np.random.default_rng(1)
    frames = [random_frames(rng, 4, 6, n_real) for n_real in (1, 3, 6)]
    nodes = np.stack([f["nodes"] for f in frames])
    mask = np.stack([f["mask"] for f in frames])
    nodes[:, :, 4] = nodes[:, :, 2]  # coincident with vessel 2, different velocity
    nodes[:, :, 5, [IDX["vx"], IDX["vy"]]] = nodes[:, :, 1, [IDX["vx"], IDX["vy"]]]  # zero relative velocity
    nodes[:, :, 3, [IDX["x"], IDX["y"]]] = nodes[:, :, 0, [IDX["x"], IDX["y"]]]
    mask[2, :, 3] = 1.0
    nodes[1, :, 4:] = rng.normal(0, 5, nodes[1, :, 4:].shape)  # garbage on padded rows (finite)
    ref = edge_features(nodes, mask)
    got32 = edge_features_torch(th.as_tensor(nodes), th.as_tensor(mask))
    assert got32.dtype == th.float32 and got32.shape == (3, 4, 6, 6, 8)
    np.testing.assert_allclose(got32.numpy(), ref, rtol=1e-4, atol=1e-5)
    got64 = edge_features_torch(th.as_tensor(nodes, dtype=th.float64), th.as_tensor(mask))
    np.testing.assert_allclose(got64.numpy(), ref, rtol=1e-12, atol=1e-12)
    # Coincident pair: bearing undefined -> 0, d 0; identical velocities -> TCPA 0, DCPA = range.
    assert np.all(ref[2, :, 2, 4, [0, 1, 2]] == 0.0)
    assert np.all(ref[2, :, 1, 5, 7] == 0.0)
    np.testing.assert_allclose(ref[2, :, 1, 5, 6], ref[2, :, 1, 5, 0])


def test_edge_features_nonfinite_padding_is_ignored() -> None:
    rng = np.random.default_rng(2)
    f = random_frames(rng, 2, 4, 2)
    clean = edge_features_torch(th.as_tensor(f["nodes"]), th.as_tensor(f["mask"]))
    f["nodes"][:, 2] = np.nan
    f["nodes"][:, 3] = np.inf
    dirty = edge_features_torch(th.as_tensor(f["nodes"]), th.as_tensor(f["mask"]))
    assert th.equal(clean, dirty)


# ---------------------------------------------------------------- GAT and temporal encoders


def test_gat_layer_matches_per_edge_loop() -> None:
    """The factored logit/value terms equal the textbook per-edge formula computed edge by edge."""
    th.manual_seed(0)
    g, n, dim, heads, hd = 2, 4, 6, 2, 3
    layer = EdgeGATLayer(dim, heads, hd, edge_values=True).double()
    x = th.randn(g, n, dim, dtype=th.float64)
    edges = th.randn(g, n, n, 8, dtype=th.float64)
    real = th.tensor([[True, True, False, True], [True, False, False, False]])
    allowed = (real[:, None, :] | th.eye(n, dtype=th.bool))[:, None]
    out, attn = layer(x, edges, allowed, return_attention=True)

    expected = th.empty_like(x)
    w = layer.proj.weight
    for gi in range(g):
        heads_out = []
        for h in range(heads):
            wh = w[h * hd : (h + 1) * hd]
            z = [wh @ x[gi, j] for j in range(n)]
            rows = []
            for i in range(n):
                keys = [j for j in range(n) if real[gi, j] or i == j]
                logit = th.stack(
                    [
                        F.leaky_relu(
                            layer.a_src[h] @ z[i]
                            + layer.a_dst[h] @ z[j]
                            + edges[gi, i, j] @ layer.edge_logit[:, h],
                            0.2,
                        )
                        for j in keys
                    ]
                )
                alpha = th.softmax(logit, 0)
                assert th.allclose(attn[gi, h, i, keys], alpha)
                rows.append(
                    sum(a * (z[j] + edges[gi, i, j] @ layer.edge_value[h]) for a, j in zip(alpha, keys))
                )
            heads_out.append(th.stack(rows))
        m = th.cat(heads_out, dim=-1)
        expected[gi] = layer.norm(x[gi] + layer.out(F.elu(m)))
    th.testing.assert_close(out, expected)
    assert th.all(attn.masked_select(~allowed.expand_as(attn)) == 0.0)


def test_sinusoidal_encoding_formula() -> None:
    pe = sinusoidal_encoding(7, 6)
    for p in (0, 3, 6):
        for i in range(3):
            assert pe[p, 2 * i].item() == pytest.approx(math.sin(p / 10000 ** (2 * i / 6)), abs=1e-6)
            assert pe[p, 2 * i + 1].item() == pytest.approx(math.cos(p / 10000 ** (2 * i / 6)), abs=1e-6)


def test_transformer_matches_torch_reference() -> None:
    """Our pre-LN encoder (with its last-token shortcut) equals torch's nn.TransformerEncoder."""
    th.manual_seed(0)
    d, heads, ffn, k = 16, 4, 32, 5
    ours = TransformerTemporalEncoder(k, d, 3, heads, ffn, 0.0).eval()
    ref_layers = []
    for layer in ours.layers:
        ref = th.nn.TransformerEncoderLayer(
            d, heads, ffn, dropout=0.0, activation="gelu", batch_first=True, norm_first=True
        )
        ref.self_attn.in_proj_weight.data.copy_(layer.attn.qkv.weight)
        ref.self_attn.in_proj_bias.data.copy_(layer.attn.qkv.bias)
        ref.self_attn.out_proj.weight.data.copy_(layer.attn.out.weight)
        ref.self_attn.out_proj.bias.data.copy_(layer.attn.out.bias)
        ref.linear1.load_state_dict(layer.ffn[0].state_dict())
        ref.linear2.load_state_dict(layer.ffn[3].state_dict())
        ref.norm1.load_state_dict(layer.norm1.state_dict())
        ref.norm2.load_state_dict(layer.norm2.state_dict())
        ref_layers.append(ref.eval())
    x = th.randn(4, k, d)
    y = x + sinusoidal_encoding(k, d)
    for ref in ref_layers:
        y = ref(y)
    expected = ours.norm(y[:, -1])
    with th.no_grad():
        th.testing.assert_close(ours(x), expected, rtol=1e-5, atol=1e-5)
        record: list[th.Tensor] = []
        th.testing.assert_close(ours(x, record), expected, rtol=1e-5, atol=1e-5)
    assert [a.shape for a in record] == [(4, heads, k, k)] * 3


# ---------------------------------------------------------------- extractor


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_output_shape_and_finite(variant: str) -> None:
    ext = build(variant)
    obs = batch(np.random.default_rng(3), 6)
    out = ext(obs)
    assert out.shape == (6, SMALL["features_dim"]) and out.dtype == th.float32
    assert th.isfinite(out).all()


@pytest.mark.parametrize("trim", [True, False])
@pytest.mark.parametrize("variant", list(VARIANTS))
def test_padded_garbage_changes_nothing(variant: str, trim: bool) -> None:
    rng = np.random.default_rng(4)
    ext = build(variant)
    ext._trim_padding &= trim  # also check the full-width path, not only the slots-trimmed one
    obs = batch(rng, 5)
    pad = obs["mask"] < 0.5
    with th.no_grad():
        ref = ext(obs)
        for garbage in (rng.normal(0, 100, obs["nodes"].shape), np.full(obs["nodes"].shape, np.nan)):
            dirty = {key: value.clone() for key, value in obs.items()}
            dirty["nodes"][pad] = th.as_tensor(garbage, dtype=th.float32)[pad]
            dirty["rules"][pad] = th.as_tensor(rng.uniform(0, 1, obs["rules"].shape), dtype=th.float32)[pad]
            assert th.equal(ext(dirty), ref)


@pytest.mark.parametrize("variant", GNN_VARIANTS)
def test_extra_padded_rows_change_nothing(variant: str) -> None:
    """The same weights on a wider space (N_max 5 → 8) with 3 extra garbage padded rows give the same output,
    and with every target padded the output equals that of a single-vessel space (N_max = 1)."""
    rng = np.random.default_rng(5)
    ext = build(variant)
    wide = build(variant, n=8, seed=1)
    wide.load_state_dict(ext.state_dict())
    wide._trim_padding = False  # the wide model must really process the garbage rows
    single = build(variant, n=1, seed=2)
    single.load_state_dict(ext.state_dict())
    obs = batch(rng, 4)
    extra = {
        "nodes": th.as_tensor(rng.normal(0, 50, (4, K, 3, N_NODE_FEATURES)), dtype=th.float32),
        "mask": th.zeros(4, K, 3),
        "rules": th.as_tensor(rng.uniform(0, 1, (4, K, 3, R)), dtype=th.float32),
    }
    wide_obs = {key: th.cat([obs[key], extra[key]], dim=2) if key in extra else obs[key] for key in obs}
    lone = batch(rng, 3, n_real=1)
    lone_single = {key: value[:, :, :1] if key != "ego" else value for key, value in lone.items()}
    with th.no_grad():
        th.testing.assert_close(wide(wide_obs), ext(obs), rtol=1e-5, atol=1e-6)
        th.testing.assert_close(single(lone_single), ext(lone), rtol=1e-5, atol=1e-6)


def test_trimming_padding_slots_is_exact() -> None:
    ext = build("transformer")
    obs = batch(np.random.default_rng(11), 6, n_real=3)
    obs["mask"][2, 1] = 0.0  # a hole before the last real slot is kept
    with th.no_grad():
        trimmed = ext(obs)
        ext._trim_padding = False
        th.testing.assert_close(trimmed, ext(obs), rtol=1e-6, atol=1e-6)
        obs["mask"][:] = 0.0  # no real vessel at all (not a valid observation) still gives numbers
        assert th.isfinite(ext(obs)).all()
        ext._trim_padding = True
        assert th.isfinite(ext(obs)).all()


@pytest.mark.parametrize("variant", [*GNN_VARIANTS, "nognn_meanmax"])
def test_target_permutation_invariance(variant: str) -> None:
    rng = np.random.default_rng(6)
    ext = build(variant)
    obs = batch(rng, 4, n_real=N)
    obs["mask"][1, :, 3:] = 0.0  # one sample with padding too
    perm = th.tensor([0, 3, 1, 4, 2])
    permuted = {key: value[:, :, perm] if key != "ego" else value for key, value in obs.items()}
    changed = {key: value.clone() for key, value in obs.items()}
    changed["nodes"][:, :, 1, IDX["x"]] += 0.5
    with th.no_grad():
        ref = ext(obs)
        th.testing.assert_close(ext(permuted), ref, rtol=1e-5, atol=1e-5)
        assert not th.allclose(ext(changed), ref, atol=1e-4)  # the output does depend on the targets


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_no_nan_when_alone(variant: str) -> None:
    rng = np.random.default_rng(7)
    for ext, obs in ((build(variant), batch(rng, 3, n_real=1)), (build(variant, n=1), batch(rng, 3, n=1))):
        ext.train()
        out = ext(obs)
        assert th.isfinite(out).all()
        out.sum().backward()
        assert all(th.isfinite(p.grad).all() for p in ext.parameters() if p.grad is not None)


def test_gradients_reach_gat() -> None:
    ext = build("transformer").train()
    ext(batch(np.random.default_rng(8), 4, n_real=N)).square().sum().backward()
    for name, p in ext.gat.named_parameters():
        assert p.grad is not None and p.grad.abs().sum() > 0, name


def test_attention_weights() -> None:
    rng = np.random.default_rng(9)
    ext = build("transformer")
    obs = batch(rng, 3)
    with pytest.raises(RuntimeError, match="record_attention"):
        ext.attention_weights()
    with th.no_grad():
        ref = ext(obs)
        ext.record_attention = True
        out = ext(obs)
    th.testing.assert_close(out, ref, rtol=1e-5, atol=1e-6)  # the recording path computes the same function
    att = ext.attention_weights()
    assert [a.shape for a in att["spatial"]] == [(3, K, SMALL["gat_heads"], N, N)] * 2
    assert [a.shape for a in att["temporal"]] == [(3, SMALL["n_heads"], K, K)] * SMALL["n_layers"]
    for a in att["spatial"] + att["temporal"]:
        th.testing.assert_close(a.sum(-1), th.ones(a.shape[:-1]))
    # Real queries give padded keys exactly zero weight.
    real = obs["mask"] > 0.5
    pad_key = (real[:, :, None, :, None] & ~real[:, :, None, None, :]).expand_as(att["spatial"][0])
    assert th.all(att["spatial"][0][pad_key] == 0.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(d_model=30, n_heads=4), "d_model"),
        (dict(gat_hidden=30, gat_heads=4), "gat_hidden"),
        (dict(encoder="cnn"), "encoder"),
        (dict(dropout=1.0), "dropout"),
        (dict(n_layers=0), "n_layers"),
        (dict(features_dim=2.5), "features_dim"),
        (dict(nognn_aggregation="sum"), "nognn_aggregation"),
        (dict(use_gnn="no"), "use_gnn"),
    ],
)
def test_invalid_kwargs(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        TEFeaturesExtractor(make_space(), **kwargs)


def test_invalid_space() -> None:
    space = make_space()
    with pytest.raises(ValueError, match="missing keys"):
        TEFeaturesExtractor(spaces.Dict({key: space[key] for key in ("nodes", "mask", "ego")}))
    bad_mask = spaces.Dict({**space.spaces, "mask": spaces.Box(0, 1, (K, N + 1), np.float32)})
    with pytest.raises(ValueError, match="mask"):
        TEFeaturesExtractor(bad_mask)
    with pytest.raises(ValueError, match=r"spaces\.Dict"):
        TEFeaturesExtractor(space["nodes"])


# ---------------------------------------------------------------- presets


def test_presets() -> None:
    paper = get_preset("paper")
    fx = paper["features_extractor_kwargs"]
    # Chen et al. 2025, Table 3.
    assert (fx["gat_layers"], fx["gat_out"], fx["d_model"], fx["n_layers"], fx["ffn"], fx["n_heads"]) == (
        2, 256, 256, 4, 1024, 8,
    )  # fmt: skip
    assert paper["net_arch"] == [256, 256]
    assert paper["sac_kwargs"] == dict(
        learning_rate=3e-4, gamma=0.99, buffer_size=1_000_000, tau=0.005, ent_coef="auto_0.2", batch_size=256
    )
    assert (paper["n_timesteps"], paper["n_envs"]) == (5_000_000, 16)
    paper["net_arch"].append(1)
    assert get_preset("paper")["net_arch"] == [256, 256]
    with pytest.raises(ValueError, match="preset name"):
        get_preset("gpu")
    kw = sac_kwargs("cpu", buffer_size=100)
    assert kw["buffer_size"] == 100 and kw["policy_kwargs"]["features_extractor_class"] is TEFeaturesExtractor
    env_space = ObservationBuilder().observation_space  # the env's own observation space
    for name in ("paper", "cpu"):
        TEFeaturesExtractor(env_space, **get_preset(name)["features_extractor_kwargs"])


# ---------------------------------------------------------------- inside SB3 SAC


class FakeWindowEnv(gym.Env):
    """Random windowed graph frames with the observation contract's layout (no dynamics)."""

    def __init__(self, episode_length: int = 1000) -> None:
        self.observation_space = make_space()
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.episode_length = episode_length
        self._t = 0

    def _obs(self) -> dict[str, np.ndarray]:
        return random_frames(self.np_random, K, N, int(self.np_random.integers(1, N + 1)))

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        super().reset(seed=seed)
        self._t = 0
        return self._obs(), {}

    def step(self, action: np.ndarray) -> tuple[dict, float, bool, bool, dict]:
        self._t += 1
        reward = -float(np.sum(np.square(action)))
        return self._obs(), reward, False, self._t >= self.episode_length, {}


@pytest.mark.parametrize("variant", ["transformer", "lstm", "gru", "mlp", "nognn"])
def test_trains_inside_sac(variant: str) -> None:
    env = FakeWindowEnv()
    policy_kwargs = dict(
        features_extractor_class=TEFeaturesExtractor,
        features_extractor_kwargs={**SMALL, **VARIANTS[variant]},
        net_arch=[16, 16],
    )
    model = SAC(
        "MultiInputPolicy", env, policy_kwargs=policy_kwargs, learning_starts=8, batch_size=8,
        buffer_size=200, seed=0, device="cpu",
    )  # fmt: skip
    actor_fx, critic_fx = model.actor.features_extractor, model.critic.features_extractor
    assert isinstance(actor_fx, TEFeaturesExtractor) and actor_fx is not critic_fx
    fxs = {"actor": actor_fx, "critic": critic_fx}
    before = {name: {k: p.detach().clone() for k, p in fx.named_parameters()} for name, fx in fxs.items()}
    model.learn(total_timesteps=24)
    model.train(gradient_steps=2, batch_size=8)
    values = model.logger.name_to_value
    assert np.isfinite(values["train/actor_loss"]) and np.isfinite(values["train/critic_loss"])
    for name, fx in fxs.items():
        changed = {k: not th.equal(before[name][k], p) for k, p in fx.named_parameters()}
        assert sum(changed.values()) > len(changed) // 2, name  # most tensors moved, not only the head
        if fx.use_gnn:
            assert changed["gat.layers.0.edge_logit"] and changed["gat.layers.1.a_src"], name
    action, _ = model.predict(env.observation_space.sample(), deterministic=True)
    assert action.shape == (2,) and np.all(np.abs(action) <= 1.0)


@pytest.mark.skipif(not th.cuda.is_available(), reason="needs CUDA")
def test_cuda_forward_matches_cpu() -> None:
    ext = build("transformer")
    obs = batch(np.random.default_rng(10), 4)
    with th.no_grad():
        ref = ext(obs)
        out = ext.to("cuda")({key: value.cuda() for key, value in obs.items()}).cpu()
    th.testing.assert_close(out, ref, rtol=1e-4, atol=1e-4)


def test_save_load_predicts_identically(tmp_path: Path) -> None:
    env = FakeWindowEnv()
    policy_kwargs = dict(
        features_extractor_class=TEFeaturesExtractor, features_extractor_kwargs=SMALL, net_arch=[16, 16]
    )
    model = SAC("MultiInputPolicy", env, policy_kwargs=policy_kwargs, buffer_size=50, seed=0, device="cpu")
    path = tmp_path / "tesac.zip"
    model.save(path)
    loaded = SAC.load(path, buffer_size=1, device="cpu")
    assert isinstance(loaded.actor.features_extractor, TEFeaturesExtractor)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        a0, _ = model.predict(obs, deterministic=True)
        a1, _ = loaded.predict(obs, deterministic=True)
        np.testing.assert_array_equal(a0, a1)


# ---------------------------------------------------------------- cheaper updates: frame inputs, shared encoder


def _sliding_pair(rng: np.random.Generator, b: int, n_real: int) -> tuple[dict[str, th.Tensor], dict[str, th.Tensor]]:
    """``obs`` and ``next_obs`` windows as the env makes them: ``next_obs`` is ``obs`` slid by one new frame."""
    long = [random_frames(rng, K + 1, N, n_real) for _ in range(b)]
    frames = {key: th.as_tensor(np.stack([o[key] for o in long])) for key in long[0]}
    return {key: v[:, :K] for key, v in frames.items()}, {key: v[:, 1:] for key, v in frames.items()}


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_frame_inputs_of_the_window_pair_match_each_window(variant: str) -> None:
    """Preparing the k + 1 distinct frames of (obs, next_obs) once and slicing gives each window's features.

    Tolerance 1e-5 relative: the padding slots are trimmed over the union (here n_real differs between the two
    windows' frames), so the matrix products run on other shapes; the dropped slots contribute exact zeros."""
    ext = build(variant)
    obs, nxt = _sliding_pair(np.random.default_rng(21), 5, n_real=3)
    nxt["mask"][:, -1, 3] = 1.0  # the new frame has one more vessel than any frame of obs
    union = {key: th.cat([obs[key], nxt[key][:, -1:]], dim=1) for key in obs}
    with th.no_grad():
        inputs = ext.prepare(union)
        tokens = ext.frame_tokens(inputs)
        assert tokens.shape == (5, K + 1, SMALL["d_model"])
        th.testing.assert_close(ext.encode_tokens(tokens[:, :K]), ext(obs), rtol=1e-5, atol=1e-6)
        th.testing.assert_close(ext.encode_tokens(tokens[:, 1:]), ext(nxt), rtol=1e-5, atol=1e-6)
        sliced = ext.encode_tokens(ext.frame_tokens(inputs.frames(slice(1, K + 1))))
        th.testing.assert_close(sliced, ext(nxt), rtol=1e-5, atol=1e-6)


def test_edge_features_skip_masking_only_when_told() -> None:
    rng = np.random.default_rng(22)
    nodes = th.as_tensor(rng.normal(size=(4, N, N_NODE_FEATURES)).astype(np.float32))
    mask = th.tensor([[1, 1, 1, 0, 0]] * 4, dtype=th.float32)
    masked = th.where(mask[..., None] > 0.5, nodes, th.zeros(()))
    assert th.equal(edge_features_torch(masked, mask, nodes_masked=True), edge_features_torch(nodes, mask))


def test_sac_kwargs_shared_encoder_options() -> None:
    from sb3_colregs.nn import SharedEncoderPolicy

    assert sac_kwargs("cpu") == sac_kwargs("cpu", shared_encoder=None)
    assert "share_features_extractor" not in sac_kwargs("cpu")["policy_kwargs"]
    assert sac_kwargs("cpu", shared_encoder="actor")["policy_kwargs"]["share_features_extractor"] is True
    critic = sac_kwargs("cpu", shared_encoder="critic")["policy_kwargs"]
    assert critic["shared_encoder"] == "critic" and "share_features_extractor" not in critic
    with pytest.raises(ValueError, match="shared_encoder"):
        sac_kwargs("cpu", shared_encoder="both")
    env = FakeWindowEnv()
    kwargs = sac_kwargs("cpu", shared_encoder="critic", buffer_size=10)
    with pytest.raises(TypeError, match="shared_encoder"):  # SB3's own policy cannot silently ignore the option
        SAC("MultiInputPolicy", env, device="cpu", **kwargs)
    with pytest.raises(ValueError, match="share_features_extractor"):
        SAC(SharedEncoderPolicy, env, device="cpu", **{**kwargs, "policy_kwargs": {
            **kwargs["policy_kwargs"], "share_features_extractor": True}})


def _shared_encoder_sac(env: gym.Env) -> SAC:
    from sb3_colregs.nn import SharedEncoderPolicy

    policy_kwargs = dict(features_extractor_class=TEFeaturesExtractor, features_extractor_kwargs=SMALL,
                         net_arch=[16, 16], shared_encoder="critic")
    return SAC(SharedEncoderPolicy, env, policy_kwargs=policy_kwargs, buffer_size=50, seed=0, device="cpu")


def test_shared_encoder_is_trained_by_the_critic_loss_only() -> None:
    model = _shared_encoder_sac(FakeWindowEnv())
    actor, critic = model.actor, model.critic
    encoder = actor.features_extractor
    assert critic.features_extractor is encoder and model.critic_target.features_extractor is not encoder
    enc_ids = {id(p) for p in encoder.parameters()}
    actor_opt = {id(p) for group in actor.optimizer.param_groups for p in group["params"]}
    critic_opt = {id(p) for group in critic.optimizer.param_groups for p in group["params"]}
    assert not enc_ids & actor_opt and enc_ids <= critic_opt
    assert {id(p) for p in actor.parameters()} - enc_ids <= actor_opt  # the actor's own layers are optimised
    obs = batch(np.random.default_rng(23), 6, n_real=3)
    actions = th.zeros(6, 2)

    def encoder_grads() -> list[th.Tensor | None]:
        return [p.grad for p in encoder.parameters()]

    model.policy.zero_grad(set_to_none=True)
    actions_pi, log_prob = actor.action_log_prob(obs)
    (log_prob.sum() + actions_pi.square().sum()).backward()  # the actor's own loss terms
    assert all(g is None for g in encoder_grads())
    assert actor.mu.weight.grad is not None and actor.mu.weight.grad.abs().sum() > 0
    q1, q2 = critic(obs, actions)
    (q1.square().mean() + q2.square().mean()).backward()
    assert all(g is not None for g in encoder_grads())
    assert encoder.gat.layers[0].edge_logit.grad.abs().sum() > 0


def test_shared_encoder_checkpoint_loads_in_plain_sac(tmp_path: Path) -> None:
    from sb3_colregs.nn import SharedEncoderPolicy

    env = FakeWindowEnv()
    model = _shared_encoder_sac(env)
    model.learn(30)
    model.train(gradient_steps=2, batch_size=8)
    model.save(tmp_path / "shared.zip")
    loaded = SAC.load(tmp_path / "shared.zip", buffer_size=1, device="cpu")
    assert type(loaded.policy) is SharedEncoderPolicy
    assert loaded.critic.features_extractor is loaded.actor.features_extractor
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0],
                                      loaded.predict(obs, deterministic=True)[0])
