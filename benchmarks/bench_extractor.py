"""Benchmark of the TE-SAC features extractor.

Measures, on a fake env with the real observation space (``ObservationBuilder`` defaults: k = 10
frames, N_max = 8 vessels, F_ego = 31) and random frames:

1. decision latency: ``model.predict`` of one observation (batch 1), p50 / p99, presets "paper" and "cpu"
   (paper reports 176 ms per TE-SAC decision);
2. SAC gradient steps/s at batch 256 (``model.train``) for "cpu", "paper" and an MLP baseline
   (``MlpPolicy`` (256, 256) on the flattened observation via ``FlattenObservation``);
3. extractor forward+backward at batch 256 for the "paper" sizes with our factored edge terms vs a
   naive GAT that embeds every edge to d dimensions before scoring it.

Usage::

    python benchmarks/bench_extractor.py [--threads 2] [--repeats 5] [--quick]

``torch.set_num_threads(--threads)``: default 1. On the shared 2-core development machine two intra-op
threads made a small SAC run 12× *slower* (each op waits for a core another process holds); on a
dedicated machine try ``--threads`` = physical cores. Batch-1 latency is reported for 1 and
``--threads`` threads. Timings are medians over repeats after a warm-up (p50/p99 over calls).
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from gymnasium.wrappers import FlattenObservation
from stable_baselines3 import SAC
from torch.nn import functional as F

from sb3_colregs.envs.graph_features import IDX, N_NODE_FEATURES
from sb3_colregs.envs.observation import ObservationBuilder
from sb3_colregs.nn import TEFeaturesExtractor, get_preset, sac_kwargs
from sb3_colregs.nn.gat import EdgeGATLayer


class FakeWindowEnv(gym.Env):
    """Random frames with the env's observation layout (1–N_max real vessels per frame)."""

    def __init__(self) -> None:
        self.observation_space = ObservationBuilder().observation_space
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.k, self.n, _ = self.observation_space["nodes"].shape
        self.f_ego = self.observation_space["ego"].shape[1]

    def _obs(self) -> dict[str, np.ndarray]:
        rng, k, n = self.np_random, self.k, self.n
        n_real = int(rng.integers(2, n + 1))
        nodes = np.zeros((k, n, N_NODE_FEATURES), np.float32)
        psi = rng.uniform(-np.pi, np.pi, (k, n_real))
        nodes[:, :n_real, [IDX["x"], IDX["y"]]] = rng.normal(0, 2, (k, n_real, 2))
        nodes[:, :n_real, [IDX["vx"], IDX["vy"]]] = rng.normal(0, 0.5, (k, n_real, 2))
        nodes[:, :n_real, IDX["cos_psi"]] = np.cos(psi)
        nodes[:, :n_real, IDX["sin_psi"]] = np.sin(psi)
        nodes[:, 0, [IDX["x"], IDX["y"], IDX["sin_psi"]]] = 0.0
        nodes[:, 0, IDX["cos_psi"]] = 1.0
        mask = np.zeros((k, n), np.float32)
        mask[:, :n_real] = 1.0
        rules = np.zeros((k, n, 6), np.float32)
        rules[:, 1:n_real, 0] = 1.0
        ego = rng.normal(0, 1, (k, self.f_ego)).astype(np.float32)
        return {"nodes": nodes, "mask": mask, "rules": rules, "ego": ego}

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        super().reset(seed=seed)
        return self._obs(), {}

    def step(self, action: np.ndarray) -> tuple[dict, float, bool, bool, dict]:
        return self._obs(), float(self.np_random.normal()), False, False, {}


class NaiveEdgeGATLayer(EdgeGATLayer):
    """Reference for the cost comparison: embeds each edge to H·d_h (W_e e_ij) and scores it with a_e."""

    def __init__(self, dim: int, n_heads: int, head_dim: int, **kwargs: Any) -> None:
        super().__init__(dim, n_heads, head_dim, **kwargs)
        self.edge_embed = th.nn.Linear(8, n_heads * head_dim, bias=False)
        self.a_edge = th.nn.Parameter(th.randn(n_heads, head_dim) * 0.1)

    def forward(
        self,
        x: th.Tensor,
        edges: th.Tensor,
        allowed: th.Tensor,
        return_attention: bool = False,
        n_queries: int | None = None,
    ) -> tuple[th.Tensor, th.Tensor | None]:
        g, n, _ = x.shape
        q = n if n_queries is None else n_queries
        z = self.proj(x).view(g, n, self.n_heads, self.head_dim)
        e = self.edge_embed(edges[:, :q]).view(g, q, n, self.n_heads, self.head_dim)  # per-edge embedding
        s_src = th.einsum("gnhd,hd->ghn", z[:, :q], self.a_src)
        s_dst = th.einsum("gnhd,hd->ghn", z, self.a_dst)
        bias = (e * self.a_edge).sum(-1).permute(0, 3, 1, 2)
        logits = F.leaky_relu(s_src[..., :, None] + s_dst[..., None, :] + bias, self.negative_slope)
        attn = th.softmax(logits.masked_fill(~allowed[:, :, :q], float("-inf")), dim=-1)
        msg = th.einsum("ghij,gjhd->ghid", attn, z) + th.einsum("ghij,gijhd->ghid", attn, e)
        msg = msg.transpose(1, 2).reshape(g, q, self.n_heads * self.head_dim)
        return self.norm(x[:, :q] + self.out(F.elu(msg))), None


def _median_time(fn: Any, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _filled_model(env: gym.Env, policy: str, kwargs: dict, n_fill: int) -> SAC:
    model = SAC(policy, env, learning_starts=0, seed=0, device="cpu", **kwargs)
    model._setup_learn(total_timesteps=1)
    obs, _ = env.reset(seed=0)
    for _ in range(n_fill):
        action = env.action_space.sample()
        nxt, reward, *_ = env.step(action)
        batch = {key: value[None] for key, value in obs.items()} if isinstance(obs, dict) else obs[None]
        nxt_b = {key: value[None] for key, value in nxt.items()} if isinstance(nxt, dict) else nxt[None]
        model.replay_buffer.add(batch, nxt_b, action[None], np.array([reward]), np.array([False]), [{}])
        obs = nxt
    return model


def latency(name: str, threads: int, n_calls: int) -> tuple[float, float]:
    th.set_num_threads(threads)
    env = FakeWindowEnv()
    model = SAC("MultiInputPolicy", env, seed=0, device="cpu", **sac_kwargs(name, buffer_size=1))
    obs = [env.reset(seed=i)[0] for i in range(16)]
    for i in range(30):
        model.predict(obs[i % 16], deterministic=True)
    times = []
    for i in range(n_calls):
        t0 = time.perf_counter()
        model.predict(obs[i % 16], deterministic=True)
        times.append(time.perf_counter() - t0)
    ms = np.array(times) * 1e3
    return float(np.percentile(ms, 50)), float(np.percentile(ms, 99))


def gradient_steps_per_s(label: str, repeats: int, steps: int, overrides: dict | None = None) -> float:
    if label == "mlp":
        env: gym.Env = FlattenObservation(FakeWindowEnv())
        kwargs = dict(batch_size=256, buffer_size=2000, policy_kwargs=dict(net_arch=[256, 256]))
        model = _filled_model(env, "MlpPolicy", kwargs, 600)
    else:
        kwargs = sac_kwargs(label, buffer_size=2000)
        kwargs["policy_kwargs"]["features_extractor_kwargs"].update(overrides or {})
        model = _filled_model(FakeWindowEnv(), "MultiInputPolicy", kwargs, 600)
    model.train(gradient_steps=2, batch_size=256)
    return steps / _median_time(lambda: model.train(gradient_steps=steps, batch_size=256), repeats)


def extractor_fwd_bwd_ms(naive: bool, repeats: int) -> float:
    env = FakeWindowEnv()
    kwargs = get_preset("paper")["features_extractor_kwargs"]
    th.manual_seed(0)
    ext = TEFeaturesExtractor(env.observation_space, **kwargs)
    if naive:
        hidden, heads = kwargs["gat_hidden"], kwargs["gat_heads"]
        ext.gat.layers = th.nn.ModuleList(
            NaiveEdgeGATLayer(hidden, heads, hidden // heads) for _ in range(len(ext.gat.layers))
        )
    obs = [env.reset(seed=i)[0] for i in range(256)]
    obs_t = {key: th.as_tensor(np.stack([o[key] for o in obs])) for key in obs[0]}

    def step() -> None:
        ext.zero_grad(set_to_none=True)
        ext(obs_t).sum().backward()

    step()
    return 1e3 * _median_time(step, repeats)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--threads", type=int, default=1, help="torch.set_num_threads for throughput runs")
    parser.add_argument("--repeats", type=int, default=5, help="timed repeats (median reported)")
    parser.add_argument("--quick", action="store_true", help="fewer calls/steps (smoke run)")
    parser.add_argument("--only", choices=("latency", "train", "gat"), help="run one section only")
    args = parser.parse_args()
    run = {"latency", "train", "gat"} if args.only is None else {args.only}
    print(f"torch {th.__version__}, {args.repeats} repeats")

    if "latency" in run:
        n_calls = 100 if args.quick else 500
        print("\n| decision latency, batch 1, model.predict | threads | p50 ms | p99 ms |\n|---|---|---|---|")
        for name in ("paper", "cpu"):
            for threads in sorted({1, 2, args.threads}):
                p50, p99 = latency(name, threads, n_calls)
                print(f"| {name} | {threads} | {p50:.2f} | {p99:.2f} |", flush=True)

    th.set_num_threads(args.threads)
    if "train" in run:
        print(f"\n| SAC gradient steps/s, batch 256 ({args.threads} threads) | steps/s |\n|---|---|")
        runs = (
            ("mlp", "mlp", 20, None),
            ("cpu", "cpu", 6, None),
            ("cpu + GAT edge values", "cpu", 6, {"gat_edge_values": True}),
            ("paper", "paper", 2, None),
        )
        for label, preset, steps, overrides in runs:
            n = max(1, steps // 2) if args.quick else steps
            print(f"| {label} | {gradient_steps_per_s(preset, args.repeats, n, overrides):.2f} |", flush=True)

    if "gat" in run:
        print(f"\n| paper extractor fwd+bwd, batch 256 ({args.threads} threads) | ms |\n|---|---|")
        for naive in (False, True):
            label = "naive per-edge embedding GAT" if naive else "factored edge terms (ours)"
            print(f"| {label} | {extractor_fwd_bwd_ms(naive, args.repeats):.1f} |", flush=True)


if __name__ == "__main__":
    main()
