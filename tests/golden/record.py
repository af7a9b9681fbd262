"""Record (or check) the golden results that pin the behaviour of the package across refactors.

Run from the repository root::

    python tests/golden/record.py            # writes tests/golden/golden.json
    python tests/golden/record.py --check    # recomputes and compares (what tests/test_golden.py does)

What is pinned, for fixed seeds:

* the deterministic actions of both shipped checkpoints on the observations of a seeded random-action rollout
  of ``ColregsCrossing-v0`` and ``ColregsDynamic-v0`` (and a hash of every observation, so the observation path
  is pinned too);
* the complete ``info["episode_metrics"]`` (and the episode return and a hash of the trajectory) of ORCA, DWA and
  both checkpoints on crossing, dynamic and Imazu episodes.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

GOLDEN = Path(__file__).with_name("golden.json")

#: (env id, env kwargs, reset seed) of the pinned episodes.
EPISODES: tuple[tuple[str, dict[str, Any], int], ...] = (
    ("ColregsCrossing-v0", {}, 11),
    ("ColregsCrossing-v0", {}, 12),
    ("ColregsDynamic-v0", {}, 21),
    ("ColregsDynamic-v0", {}, 22),
    ("ColregsImazu-v0", {"case": 10}, 31),
    ("ColregsImazu-v0", {"case": 17}, 32),
)
CONTROLLERS: tuple[str, ...] = ("orca", "dwa", "tesac_static_cpu", "tesac_dynamic_cpu")
#: (env id, reset seed, number of observations) of the pinned action rollouts.
ACTION_ROLLOUTS: tuple[tuple[str, int, int], ...] = (("ColregsCrossing-v0", 5, 150), ("ColregsDynamic-v0", 6, 150))


def _digest(*arrays: np.ndarray) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()[:24]


def obs_digest(obs: dict[str, np.ndarray]) -> str:
    return _digest(*(obs[k] for k in sorted(obs)))


def _model(name: str) -> Any:
    import torch
    from stable_baselines3 import SAC

    # Float reductions depend on the number of intra-op threads: pin it, so that the golden actions are the same
    # on every machine (and in every pytest-xdist worker).
    torch.set_num_threads(1)

    from sb3_colregs.pretrained import checkpoint_path

    return SAC.load(checkpoint_path(name), device="cpu", buffer_size=1)


def _controller(name: str, env: Any) -> Any:
    from sb3_colregs.control import SB3Controller, load_controller

    if name.startswith("tesac_"):
        return SB3Controller(_model(name), env, name=name)
    return load_controller(name)


def run_actions(env_id: str, seed: int, n: int, models: dict[str, Any]) -> dict[str, Any]:
    """Observation digests and each checkpoint's deterministic actions along a seeded random-action rollout."""
    import gymnasium as gym

    env = gym.make(env_id)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    digests: list[str] = []
    actions: dict[str, list[list[float]]] = {k: [] for k in models}
    for _ in range(n):
        digests.append(obs_digest(obs))
        for k, m in models.items():
            a, _ = m.predict(obs, deterministic=True)
            actions[k].append(np.asarray(a, dtype=np.float32).tolist())
        obs, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        if term or trunc:
            obs, _ = env.reset(seed=int(rng.integers(2**31)))
    env.close()
    return {"obs_digests": digests, "actions": actions}


def run_episode(env_id: str, kwargs: dict[str, Any], seed: int, controller: str) -> dict[str, Any]:
    """The episode metrics, return and trajectory digest of one controller on one seeded episode."""
    import gymnasium as gym

    from sb3_colregs.evaluation.runner import jsonable

    env = gym.make(env_id, **kwargs)
    ctrl = _controller(controller, env)
    obs, _ = env.reset(seed=seed)
    ctrl.reset(env)
    ret, steps = 0.0, 0
    while True:
        obs, r, term, trunc, info = env.step(ctrl.act(env, obs))
        ret += float(r)
        steps += 1
        if term or trunc:
            break
    traj = env.unwrapped.world.trajectory()
    out = {
        "metrics": jsonable(info["episode_metrics"]),
        "return": ret,
        "steps": steps,
        "trajectory": _digest(traj.time, traj.position, traj.heading, traj.course, traj.speed),
    }
    env.close()
    return out


def episode_key(env_id: str, kwargs: dict[str, Any], seed: int, controller: str) -> str:
    extra = ",".join(f"{k}={v}" for k, v in sorted(kwargs.items()))
    return f"{controller}|{env_id}|{extra}|{seed}"


def record() -> dict[str, Any]:
    import sb3_colregs  # noqa: F401 (registers the envs)

    models = {name: _model(name) for name in CONTROLLERS if name.startswith("tesac_")}
    out: dict[str, Any] = {"actions": {}, "episodes": {}}
    for env_id, seed, n in ACTION_ROLLOUTS:
        out["actions"][f"{env_id}|{seed}"] = run_actions(env_id, seed, n, models)
    for env_id, kwargs, seed in EPISODES:
        for c in CONTROLLERS:
            key = episode_key(env_id, kwargs, seed, c)
            out["episodes"][key] = run_episode(env_id, kwargs, seed, c)
            print(key, out["episodes"][key]["metrics"]["success"], out["episodes"][key]["steps"], flush=True)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with golden.json instead of writing it")
    args = parser.parse_args(argv)
    result = json.loads(json.dumps(record()))
    if args.check:
        golden = json.loads(GOLDEN.read_text())
        if golden != result:
            print("golden results differ", file=sys.stderr)
            return 1
        print("golden results identical")
        return 0
    GOLDEN.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
