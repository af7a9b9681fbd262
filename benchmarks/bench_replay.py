"""Replay benchmarks: memory per transition, add / sample throughput, SAC vs TESAC gradient steps per second.

Observation layout of the real env (``ObservationBuilder`` defaults: k = 10, N_max = 8, its ego size), data from
the windowed fake env of ``tests/test_buffers.py``. Timings are medians over repeats after a warm-up.

Run: ``python benchmarks/bench_replay.py`` (``--quick`` for a short run).
"""

from __future__ import annotations

import argparse
import copy
import importlib.util
import statistics
import time
from pathlib import Path

import numpy as np
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.buffers import DictReplayBuffer
from stable_baselines3.common.logger import Logger

from sb3_colregs.envs.observation import ObservationBuilder
from sb3_colregs.tesac import TESAC, FrameReplayBuffer, PrioritizedFrameReplayBuffer

_spec = importlib.util.spec_from_file_location(
    "_fake_windowed_env", Path(__file__).resolve().parents[1] / "tests" / "test_buffers.py"
)
_fake = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_fake)


def make_venv(n_envs: int, window: int, n_vessels: int, n_ego: int):
    from gymnasium.wrappers import TimeLimit
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([
        lambda i=i: TimeLimit(_fake.WindowedFakeEnv(i, window, n_vessels, n_ego, p_terminate=0.005), 300)
        for i in range(n_envs)
    ])
    venv.seed(0)
    return venv


def record(venv, n_steps: int) -> list[tuple]:
    """Transitions as SB3's ``_store_transition`` passes them to ``add``."""
    rng = np.random.default_rng(0)
    out = []
    obs = venv.reset()
    for _ in range(n_steps):
        action = rng.uniform(-1, 1, (venv.num_envs, 2)).astype(np.float32)
        new_obs, rewards, dones, infos = venv.step(action)
        next_obs = copy.deepcopy(new_obs)
        for i, done in enumerate(dones):
            if done:
                for key in next_obs:
                    next_obs[key][i] = infos[i]["terminal_observation"][key]
        out.append((obs, next_obs, action, rewards, dones, infos))
        obs = new_obs
    return out


def median_rate(fn, n_items: int, repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return n_items / statistics.median(times)


def obs_bytes(buffer) -> int:
    if isinstance(buffer, FrameReplayBuffer):
        return buffer.observation_nbytes
    return sum(a.nbytes for a in (*buffer.observations.values(), *buffer.next_observations.values()))


def total_bytes(buffer) -> int:
    return obs_bytes(buffer) + sum(
        getattr(buffer, name).nbytes for name in ("actions", "rewards", "dones", "timeouts", "episode_steps", "levels")
        if hasattr(buffer, name)
    ) + (buffer.tree._sum.nbytes + buffer.tree._min.nbytes if hasattr(buffer, "tree") else 0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--n-envs", type=int, default=4)
    args = parser.parse_args()
    th.set_num_threads(1)
    repeats = 3 if args.quick else 7
    builder = ObservationBuilder()
    k, n, n_ego = builder.window, builder.max_vessels, builder.ego_dim
    venv = make_venv(args.n_envs, k, n, n_ego)
    space, act = venv.observation_space, venv.action_space
    n_add = 500 if args.quick else 2000
    stream = record(venv, n_add)
    capacity = 20_000 * args.n_envs
    classes = {"SB3 DictReplayBuffer": DictReplayBuffer, "FrameReplayBuffer": FrameReplayBuffer,
               "PrioritizedFrameReplayBuffer": PrioritizedFrameReplayBuffer}
    frame = sum(int(np.prod(sp.shape[1:])) * 4 for sp in space.spaces.values())
    print(f"layout k={k} N_max={n} F_ego={n_ego}: one frame = {frame} B; n_envs={args.n_envs}; torch threads=1")
    print(f"{'buffer':30s} {'obs B/trans':>12s} {'frames':>7s} {'total B/trans':>14s} "
          f"{'add trans/s':>12s} {'sample(256)/s':>14s}")
    for name, cls in classes.items():
        buffer = cls(capacity, space, act, device="cpu", n_envs=args.n_envs)
        per_trans = obs_bytes(buffer) / capacity

        def add_all(buffer=buffer) -> None:
            buffer.reset()
            for tr in stream:
                buffer.add(*tr)

        add_rate = median_rate(add_all, n_add * args.n_envs, repeats)
        sample_rate = median_rate(lambda buffer=buffer: [buffer.sample(256) for _ in range(20)], 20, repeats)
        print(f"{name:30s} {per_trans:12.0f} {per_trans / frame:7.1f} {total_bytes(buffer) / capacity:14.0f} "
              f"{add_rate:12.0f} {sample_rate:14.1f}")

    print("\ngradient steps/s (MultiInputPolicy, CombinedExtractor, net_arch [256, 256], batch 256, 1 thread)")
    gsteps = 20 if args.quick else 50
    for name, algo, kwargs in [
        ("SAC + DictReplayBuffer", SAC, {}),
        ("TESAC uniform (frame buffer)", TESAC, {"prioritized_replay": False}),
        ("TESAC PER", TESAC, {}),
    ]:
        model = algo("MultiInputPolicy", venv, buffer_size=capacity, learning_starts=10**9, batch_size=256,
                     seed=0, device="cpu", **kwargs)
        for tr in stream:
            model.replay_buffer.add(*tr)
        model.set_logger(Logger(folder=None, output_formats=[]))
        model._current_progress_remaining = 0.5
        rate = median_rate(lambda model=model: model.train(gsteps, 256), gsteps, repeats)
        print(f"{name:30s} {rate:8.1f}")


if __name__ == "__main__":
    main()
