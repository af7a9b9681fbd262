"""Benchmark of a training update: SAC gradient steps/s of TE-SAC against a plain MLP SAC, and env steps/s.

    python benchmarks/bench_train.py [--batch-size 256] [--steps 3] [--repeats 5] [--env-steps 500] [--quick]
    python benchmarks/bench_train.py --only env --env-steps 1 --repeats 1 --learn 6000   # learning comparison

1. Gradient steps/s at ``--batch-size`` (default 256, as issue #13) of

   - ``mlp``: SB3 ``SAC("MlpPolicy")`` (net_arch (256, 256)) on ``Pendulum-v1``, the reference point;
   - TE-SAC (``TESAC`` with prioritized replay, preset ``cpu``) on the stage-1 env ``ColregsStatic-v0``, with the
     replay buffer filled by ``learn`` at random actions (the recipe's warm-up; ``--env fake``: the fake env of
     ``bench_extractor.py``, 2–8 real vessels per frame, where the GAT has work to do; stage 1 has the own ship
     alone): ``sb3 passes`` (SB3's five
     extractor passes per step, ``TESAC.fast_updates = False``), ``default`` (shared frame inputs and tokens, same
     values), ``shared actor`` (SB3's ``share_features_extractor=True``, trained by the actor loss) and
     ``shared critic`` (``sac_kwargs(..., shared_encoder="critic")``, trained by the critic loss);

   each repeat times ``--steps`` calls of ``model.train`` for every variant in turn (so that a loaded machine slows
   all of them alike); the table gives the median over repeats and the ratio ``mlp / variant`` (how many times
   slower than the MLP step).
2. Env steps/s of ``ColregsStatic-v0``: a plain ``env.step`` loop at random actions (resets not timed), and the
   same steps through ``TESAC.learn`` before ``learning_starts`` (SB3's collection loop and the frame replay
   buffer's ``add``, no gradient step).
3. ``--learn N`` (off by default; minutes): a learning comparison of the extractor layouts on stage 1. Each of
   ``default``, ``shared actor`` and ``shared critic`` trains N env steps with the stage-1 recipe
   (``hyperparams/tesac.yml``, entry ``ColregsStatic-v0``: ``cpu`` preset, PER, 1 gradient step per 2 env steps,
   ``learning_starts`` 2000), seed ``--seed``, then runs ``--eval-episodes`` deterministic episodes (seeds
   10 000 + i); printed: success rate, mean return, training wall time. One seed and small budgets: a smoke
   comparison, not a result.

``torch.set_num_threads(--threads)``, default 1 (see ``bench_extractor.py`` on shared machines).
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import SAC

import sb3_colregs  # noqa: F401  (registers the envs)
from sb3_colregs.nn import sac_kwargs
from sb3_colregs.tesac import TESAC

ENV_ID = "ColregsStatic-v0"
#: label → (shared_encoder, fast_updates)
VARIANTS: dict[str, tuple[str | None, bool]] = {
    "sb3 passes": (None, False),
    "default": (None, True),
    "shared actor": ("actor", True),
    "shared critic": ("critic", True),
}


def mlp_model(batch_size: int) -> SAC:
    """SAC MlpPolicy on Pendulum-v1 with a filled buffer.

    :param batch_size: the train batch size (the buffer is filled with 4 batches).
    """
    model = SAC("MlpPolicy", "Pendulum-v1", learning_starts=10**9, batch_size=batch_size, seed=0, device="cpu")
    model.learn(4 * batch_size)
    return model


def make_env(name: str) -> gym.Env:
    """:param name: a Gymnasium id, or ``"fake"``: ``bench_extractor.FakeWindowEnv`` (random frames with 2–8 real
        vessels, the setting of issue #13's measurement). :return: the env."""
    if name == "fake":
        from bench_extractor import FakeWindowEnv  # same folder; run as a script

        class SlidingFakeEnv(FakeWindowEnv):
            """FakeWindowEnv whose window slides by one random frame per step (the frame buffer checks it)."""

            def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
                obs, info = super().reset(seed=seed, options=options)
                self.window = {key: np.repeat(v[-1:], self.k, axis=0) for key, v in obs.items()}
                return {key: v.copy() for key, v in self.window.items()}, info

            def step(self, action: np.ndarray) -> tuple[dict, float, bool, bool, dict]:
                new = self._obs()
                self.window = {key: np.concatenate([v[1:], new[key][-1:]]) for key, v in self.window.items()}
                return {key: v.copy() for key, v in self.window.items()}, float(self.np_random.normal()), False, \
                    False, {}

        return SlidingFakeEnv()
    return gym.make(name)


def tesac_model(shared_encoder: str | None, fast: bool, n_fill: int, batch_size: int, env: str = ENV_ID) -> TESAC:
    """TE-SAC (``cpu`` preset) on ``env`` with ``n_fill`` random-action transitions in its buffer.

    :param shared_encoder: ``sac_kwargs``'s option.
    :param fast: ``TESAC.fast_updates``.
    :param n_fill: env steps collected before timing.
    :param batch_size: the train batch size.
    :param env: see :func:`make_env`.
    """
    kwargs = sac_kwargs("cpu", shared_encoder=shared_encoder, buffer_size=max(n_fill, 1000), batch_size=batch_size,
                        learning_starts=10**9)
    model = TESAC("MultiInputPolicy", make_env(env), seed=0, device="cpu", **kwargs)
    model.fast_updates = fast
    model.learn(n_fill)
    return model


def time_calls(fn: Callable[[], None]) -> float:
    """:param fn: the timed call. :return: its wall time in s."""
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def gradient_steps(batch_size: int, steps: int, repeats: int, n_fill: int, env: str) -> dict[str, float]:
    """Median gradient steps/s per variant (``mlp`` first)."""
    models: dict[str, SAC] = {"mlp": mlp_model(batch_size)}
    for label, (shared, fast) in VARIANTS.items():
        models[label] = tesac_model(shared, fast, n_fill, batch_size, env)
    counts = {label: (5 * steps if label == "mlp" else steps) for label in models}
    for model in models.values():  # warm-up (first-call allocations)
        model.train(gradient_steps=1, batch_size=batch_size)
    rates: dict[str, list[float]] = {label: [] for label in models}
    for _ in range(repeats):
        for label, model in models.items():
            n = counts[label]
            rates[label].append(n / time_calls(lambda m=model, n=n: m.train(gradient_steps=n, batch_size=batch_size)))
    return {label: statistics.median(r) for label, r in rates.items()}


def env_steps(n: int, repeats: int) -> tuple[float, float]:
    """Median env steps/s of a plain ``env.step`` loop and of ``TESAC.learn`` before ``learning_starts``."""
    plain: list[float] = []
    collect: list[float] = []
    for r in range(repeats):
        env = gym.make(ENV_ID)
        rng = np.random.default_rng(r)
        env.reset(seed=r)
        busy = 0.0
        for _ in range(n):
            action = rng.uniform(-1.0, 1.0, 2).astype(np.float32)
            t0 = time.perf_counter()
            _, _, term, trunc, _ = env.step(action)
            busy += time.perf_counter() - t0
            if term or trunc:
                env.reset()
        plain.append(n / busy)
        kwargs = sac_kwargs("cpu", buffer_size=n + 10, learning_starts=10**9)
        model = TESAC("MultiInputPolicy", gym.make(ENV_ID), seed=r, device="cpu", **kwargs)
        collect.append(n / time_calls(lambda m=model: m.learn(n)))
    return statistics.median(plain), statistics.median(collect)


def learning_comparison(n_steps: int, eval_episodes: int, seed: int) -> None:
    """Train each extractor layout on stage 1 with the recipe's hyperparameters, evaluate, print a table."""
    from pathlib import Path

    from sb3_colregs.training.hyperparams import load_hyperparams, resolve_model_kwargs

    path = Path(__file__).resolve().parents[1] / "hyperparams" / "tesac.yml"
    resolved = resolve_model_kwargs("tesac", load_hyperparams(path, ENV_ID), n_timesteps=n_steps,
                                    buffer_size=max(n_steps, 1000))
    print(f"\n| {ENV_ID}, {n_steps} env steps, seed {seed} | success ({eval_episodes} ep.) | mean return | "
          "train s |\n|---|---|---|---|")
    for label in ("default", "shared actor", "shared critic"):
        shared = VARIANTS[label][0]
        kwargs = {**resolved.model_kwargs, "policy_kwargs": dict(resolved.model_kwargs["policy_kwargs"])}
        if shared == "actor":
            kwargs["policy_kwargs"]["share_features_extractor"] = True
        elif shared == "critic":
            kwargs["policy_kwargs"]["shared_encoder"] = "critic"
        model = TESAC(resolved.policy, gym.make(ENV_ID), seed=seed, device="cpu", **kwargs)
        wall = time_calls(lambda m=model: m.learn(n_steps))
        env = gym.make(ENV_ID)
        successes, returns = 0, []
        for i in range(eval_episodes):
            obs, _ = env.reset(seed=10_000 + i)
            done, ret, info = False, 0.0, {}
            while not done:
                action, _ = model.predict(obs, deterministic=True)
                obs, reward, term, trunc, info = env.step(action)
                ret += float(reward)
                done = term or trunc
            successes += bool(info.get("episode_metrics", {}).get("success", False))
            returns.append(ret)
        print(f"| {label} | {successes}/{eval_episodes} | {np.mean(returns):.1f} | {wall:.0f} |", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--batch-size", type=int, default=256, help="SAC batch size (the cpu recipe uses 64)")
    parser.add_argument("--steps", type=int, default=3, help="TE-SAC gradient steps per timed call (MLP: 5×)")
    parser.add_argument("--repeats", type=int, default=5, help="timed repeats (median reported)")
    parser.add_argument("--fill", type=int, default=1000, help="random-action env steps in each TE-SAC buffer")
    parser.add_argument("--env-steps", type=int, default=500, help="env steps per env-throughput repeat")
    parser.add_argument("--env", default=ENV_ID, help="env of the TE-SAC gradient steps ('fake': issue #13's)")
    parser.add_argument("--threads", type=int, default=1, help="torch.set_num_threads")
    parser.add_argument("--quick", action="store_true", help="3 repeats, 2 steps, smaller buffers (smoke run)")
    parser.add_argument("--only", choices=("train", "env"), help="run one section only")
    parser.add_argument("--learn", type=int, default=0, help="env steps per layout of the learning comparison")
    parser.add_argument("--eval-episodes", type=int, default=10, help="evaluation episodes of --learn")
    parser.add_argument("--seed", type=int, default=0, help="training seed of --learn")
    args = parser.parse_args()
    if args.quick:
        args.repeats, args.steps, args.fill, args.env_steps = 3, 2, max(args.batch_size, 400), 200
    th.set_num_threads(args.threads)
    print(f"torch {th.__version__}, {args.threads} thread(s), {args.repeats} repeats, medians")

    if args.only in (None, "train"):
        rates = gradient_steps(args.batch_size, args.steps, args.repeats, args.fill, args.env)
        mlp = rates["mlp"]
        print(f"\n| gradient steps/s, batch {args.batch_size} | steps/s | × slower than MLP |\n|---|---|---|")
        print(f"| SAC MlpPolicy, Pendulum-v1 | {mlp:.2f} | 1 |")
        for label in VARIANTS:
            print(f"| TE-SAC cpu on {args.env}, {label} | {rates[label]:.2f} | {mlp / rates[label]:.1f} |", flush=True)
        base = rates["sb3 passes"]
        print("\nspeed-up over SB3's passes: " + ", ".join(
            f"{label} {rates[label] / base:.2f}×" for label in VARIANTS if label != "sb3 passes"))

    if args.only in (None, "env"):
        plain, collect = env_steps(args.env_steps, args.repeats)
        print(f"\n| {ENV_ID} env steps/s | steps/s |\n|---|---|")
        print(f"| plain env.step loop, random actions | {plain:.0f} |")
        print(f"| TESAC.learn collection before learning_starts | {collect:.0f} |")

    if args.learn > 0:
        learning_comparison(args.learn, args.eval_episodes, args.seed)


if __name__ == "__main__":
    main()
