"""Frame-deduplicated window replay buffers: rebuilt windows equal the env's, memory, PER sampling and weights.

The fake env below emits the windowed ``Dict`` exactly as the observation contract says (k copies of the first
frame at reset, slide by one each step, fresh arrays), with every frame encoding (env, episode, step) so that a
window rebuilt from the wrong slot, env or episode cannot match. It is also used by ``test_tesac.py`` and
``benchmarks/bench_replay.py``.
"""

from __future__ import annotations

import copy
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.wrappers import TimeLimit
from scipy import stats
from stable_baselines3.common.buffers import DictReplayBuffer
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from sb3_colregs.tesac.buffers import FrameReplayBuffer, PrioritizedFrameReplayBuffer, priority_level


class WindowedFakeEnv(gym.Env):
    """Env with the windowed graph observation layout; frame values encode (env_id, episode, step).

    :param env_id: identifier written into every frame.
    :param window: k.
    :param n_vessels: N.
    :param n_ego: F_ego.
    :param p_terminate: per-step termination probability (time limits come from ``TimeLimit``).
    """

    #: ``nodes[..., 0, 0]`` of a frame is its code env_id * 1e5 + episode * 1e3 + step.
    KEY_SCALE: ClassVar[dict[str, int]] = {"nodes": 1, "mask": 2, "rules": 3, "ego": 4}

    def __init__(self, env_id: int = 0, window: int = 4, n_vessels: int = 3, n_ego: int = 5,
                 p_terminate: float = 0.08) -> None:
        super().__init__()
        self.env_id, self.window, self.p_terminate = env_id, window, p_terminate
        k, n = window, n_vessels
        box = lambda *shape: spaces.Box(-np.inf, np.inf, shape, np.float32)  # noqa: E731
        self.observation_space = spaces.Dict(
            {"nodes": box(k, n, 10), "mask": box(k, n), "rules": box(k, n, 6), "ego": box(k, n_ego)}
        )
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._shapes = {key: sp.shape[1:] for key, sp in self.observation_space.spaces.items()}
        self.episode = -1
        self.t = 0
        self._frames: list[dict[str, np.ndarray]] = []

    def frame(self, episode: int, t: int) -> dict[str, np.ndarray]:
        code = np.float32(self.env_id * 100_000 + episode * 1_000 + t)
        out = {}
        for key, shape in self._shapes.items():
            grid = np.arange(int(np.prod(shape)), dtype=np.float32).reshape(shape)
            out[key] = code * np.float32(self.KEY_SCALE[key]) + np.float32(0.5) * grid
        return out

    def _obs(self) -> dict[str, np.ndarray]:
        return {key: np.stack([f[key] for f in self._frames]) for key in self._shapes}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.episode += 1
        self.t = 0
        self._frames = [self.frame(self.episode, 0)] * self.window
        return self._obs(), {}

    def step(self, action: np.ndarray):
        self.t += 1
        self._frames = [*self._frames[1:], self.frame(self.episode, self.t)]
        terminated = bool(self.np_random.random() < self.p_terminate)
        reward = float(self.env_id * 100_000 + self.episode * 1_000 + self.t)
        info = {"near_miss": (self.t + self.episode) % 3 == 1}
        return self._obs(), reward, terminated, False, info


def make_venv(n_envs: int, window: int = 4, max_steps: int = 12, seed: int = 0) -> DummyVecEnv:
    venv = DummyVecEnv(
        [lambda i=i: TimeLimit(WindowedFakeEnv(i, window), max_episode_steps=max_steps) for i in range(n_envs)]
    )
    venv.seed(seed)
    return venv


def fill(buffer: FrameReplayBuffer, venv: DummyVecEnv, n_steps: int, seed: int = 0) -> dict[tuple[int, int], dict]:
    """Run the env with random actions, store as SB3's ``_store_transition`` does, and return the ground
    truth per (slot, env): the env's own obs/next_obs windows, done, truncation and the global add index."""
    rng = np.random.default_rng(seed)
    truth: dict[tuple[int, int], dict] = {}
    obs = venv.reset()
    for g in range(n_steps):
        action = rng.uniform(-1, 1, (venv.num_envs, 2)).astype(np.float32)
        new_obs, rewards, dones, infos = venv.step(action)
        next_obs = copy.deepcopy(new_obs)
        for i, done in enumerate(dones):
            if done:
                for key in next_obs:
                    next_obs[key][i] = infos[i]["terminal_observation"][key]
        pos = buffer.pos
        buffer.add(obs, next_obs, action, rewards, dones, infos)
        for i in range(venv.num_envs):
            truth[(pos, i)] = {
                "obs": {k: v[i].copy() for k, v in obs.items()},
                "next_obs": {k: v[i].copy() for k, v in next_obs.items()},
                "done": bool(dones[i]),
                "truncated": bool(infos[i].get("TimeLimit.truncated", False)),
                "reward": rewards[i],
                "action": action[i],
                "step": round(float(obs["nodes"][i, -1, 0, 0])) % 1_000,  # decoded from the frame
                "g": g,
                # the rule of priority_level, written out: terminated -> 2, near miss -> 1, else 0
                "level": 2 if dones[i] and not infos[i].get("TimeLimit.truncated", False)
                else int(infos[i]["near_miss"]),
            }
        obs = new_obs
    return truth


def _expected_valid(truth: dict, buffer: FrameReplayBuffer) -> dict[tuple[int, int], bool]:
    """Independent oracle: a transition is samplable iff the adds its window needs are still in the buffer."""
    g_last = max(rec["g"] for rec in truth.values())
    g_oldest = g_last - buffer.buffer_size + 1
    return {key: rec["g"] - min(rec["step"], buffer.window - 1) >= g_oldest for key, rec in truth.items()}


@pytest.mark.parametrize("n_envs", [1, 3])
@pytest.mark.parametrize("prioritized", [False, True])
def test_rebuilt_windows_equal_env_windows_after_wrap(n_envs: int, prioritized: bool) -> None:
    venv = make_venv(n_envs, window=4, max_steps=12, seed=n_envs)
    cls = PrioritizedFrameReplayBuffer if prioritized else FrameReplayBuffer
    buffer = cls(23 * n_envs, venv.observation_space, venv.action_space, device="cpu", n_envs=n_envs, seed=0)
    truth = fill(buffer, venv, n_steps=80)  # wraps 3 times
    assert buffer.full
    stored = {key: rec for key, rec in truth.items() if rec["g"] >= 80 - buffer.buffer_size}
    assert len(stored) == buffer.buffer_size * n_envs
    expected_valid = _expected_valid(stored, buffer)
    assert any(r["done"] and not r["truncated"] for r in stored.values())  # terminations
    assert any(r["truncated"] for r in stored.values())  # time-limit truncations
    assert not all(expected_valid.values())  # some windows were cut by the wrap
    keys = sorted(stored)
    b = np.array([k[0] for k in keys])
    e = np.array([k[1] for k in keys])
    valid = buffer.is_valid(b, e)
    np.testing.assert_array_equal(valid, [expected_valid[k] for k in keys])
    obs, next_obs = buffer.windows(b[valid], e[valid])
    for row, key in enumerate(np.array(keys)[valid]):
        rec = stored[tuple(key)]
        for name in obs:
            np.testing.assert_array_equal(obs[name][row], rec["obs"][name])
            np.testing.assert_array_equal(next_obs[name][row], rec["next_obs"][name])
    samples = buffer.get_samples(b[valid], e[valid])
    recs = [stored[tuple(k)] for k in np.array(keys)[valid]]
    np.testing.assert_array_equal(samples.dones.numpy().ravel(), [r["done"] and not r["truncated"] for r in recs])
    np.testing.assert_array_equal(samples.rewards.numpy().ravel(), np.float32([r["reward"] for r in recs]))
    np.testing.assert_array_equal(samples.actions.numpy(), [r["action"] for r in recs])
    with pytest.raises(ValueError, match="overwritten"):
        buffer.windows(b[~valid][:1], e[~valid][:1])
    if prioritized:
        leaves = b * n_envs + e
        assert np.all(buffer.tree[leaves[valid]] > 0) and np.all(buffer.tree[leaves[~valid]] == 0)


@pytest.mark.parametrize("prioritized", [False, True])
def test_sampled_windows_follow_the_padding_rule(prioritized: bool) -> None:
    """Every sampled window is frames (same env, same episode, steps max(0, s-k+1..s)) of the fake env."""
    k = 4
    venv = make_venv(3, window=k, max_steps=9, seed=5)
    cls = PrioritizedFrameReplayBuffer if prioritized else FrameReplayBuffer
    buffer = cls(3 * 17, venv.observation_space, venv.action_space, device="cpu", n_envs=3, seed=1)
    fill(buffer, venv, n_steps=60)
    reference = WindowedFakeEnv(0, k)
    for _ in range(5):
        data = buffer.sample(64)
        nodes = data.observations["nodes"].numpy()
        next_nodes = data.next_observations["nodes"].numpy()
        for win, nxt in zip(nodes, next_nodes):
            code = round(float(win[-1, 0, 0]))
            env_id, episode, s = code // 100_000, code // 1_000 % 100, code % 1_000
            steps = np.maximum(0, s - k + 1 + np.arange(k))
            reference.env_id = env_id
            np.testing.assert_array_equal(win, np.stack([reference.frame(episode, t)["nodes"] for t in steps]))
            np.testing.assert_array_equal(nxt, np.stack([reference.frame(episode, t)["nodes"]
                                                         for t in np.maximum(0, s - k + 2 + np.arange(k))]))


def test_bytes_per_transition_at_most_two_frames() -> None:
    venv = make_venv(2, window=10)
    space = venv.observation_space
    frame_bytes = sum(int(np.prod(sp.shape[1:])) * 4 for sp in space.spaces.values())
    ours = FrameReplayBuffer(1000, space, venv.action_space, device="cpu", n_envs=2)
    sb3 = DictReplayBuffer(1000, space, venv.action_space, device="cpu", n_envs=2)
    capacity = 1000
    assert ours.frame_nbytes == frame_bytes
    assert ours.observation_nbytes / capacity <= 2 * frame_bytes
    sb3_bytes = sum(a.nbytes for a in sb3.observations.values()) + sum(a.nbytes for a in sb3.next_observations.values())
    assert sb3_bytes / capacity == 2 * 10 * frame_bytes  # SB3 stores both k-windows whole


def test_vecnormalize_is_applied_to_rebuilt_windows() -> None:
    venv = VecNormalize(make_venv(2, window=3), norm_obs=True, norm_reward=True)
    buffer = FrameReplayBuffer(40, venv.observation_space, venv.action_space, device="cpu", n_envs=2)
    truth = fill(buffer, venv.venv, n_steps=15)  # store raw observations, as SB3 does
    for rms in venv.obs_rms.values():
        rms.mean[...] = 3.0
        rms.var[...] = 1e10  # frame values are up to ~1e5: normalised values stay inside the clip range
    samples = buffer.get_samples(np.array([4, 9]), np.array([1, 0]), env=venv)
    for row, slot in enumerate([(4, 1), (9, 0)]):
        expected = venv.normalize_obs({k: v[None] for k, v in truth[slot]["obs"].items()})
        for key in expected:
            np.testing.assert_allclose(samples.observations[key].numpy()[row], expected[key][0], rtol=1e-6)


def test_contract_violations_raise() -> None:
    venv = make_venv(1, window=3)
    space, act = venv.observation_space, venv.action_space
    with pytest.raises(ValueError, match="optimize_memory_usage"):
        FrameReplayBuffer(10, space, act, optimize_memory_usage=True)
    with pytest.raises(ValueError, match="Dict"):
        FrameReplayBuffer(10, spaces.Box(0, 1, (3, 2)), act)
    bad = spaces.Dict({"a": spaces.Box(0, 1, (3, 2)), "b": spaces.Box(0, 1, (4, 2))})
    with pytest.raises(ValueError, match="window length"):
        FrameReplayBuffer(10, bad, act)
    buffer = PrioritizedFrameReplayBuffer(10, space, act, device="cpu")
    env = WindowedFakeEnv(0, 3)
    f = [env.frame(0, t) for t in range(4)]
    window = lambda *ts: {k: np.stack([f[t][k] for t in ts])[None] for k in f[0]}  # noqa: E731
    a, r, d = np.zeros((1, 2)), np.zeros(1), np.zeros(1, dtype=bool)
    with pytest.raises(ValueError, match="reset window"):  # mid-episode window, nothing before it stored
        buffer.add(window(0, 1, 2), window(1, 2, 3), a, r, d, [{}])
    with pytest.raises(ValueError, match="slid by one"):
        buffer.add(window(0, 0, 0), window(0, 1, 1), a, r, d, [{}])
    for kwargs, name in [({"alpha": 1.5}, "alpha"), ({"beta": -0.1}, "beta"), ({"eps": 0.0}, "eps"),
                         ({"level_floors": (1.0, 2.0)}, "level_floors")]:
        with pytest.raises(ValueError, match=name):
            PrioritizedFrameReplayBuffer(10, space, act, **kwargs)


def test_buffer_size_one_constructs() -> None:
    """``SAC.load(path, buffer_size=1)`` builds the saved buffer class with one slot."""
    venv = make_venv(3, window=4)
    buffer = PrioritizedFrameReplayBuffer(1, venv.observation_space, venv.action_space, device="cpu", n_envs=3)
    assert buffer.buffer_size == 1 and buffer.tree.capacity == 3


def _filled_per(alpha: float, floors=(0.0, 0.0, 0.0), n_steps: int = 30):
    venv = make_venv(2, window=3, max_steps=10, seed=3)
    buffer = PrioritizedFrameReplayBuffer(2 * 200, venv.observation_space, venv.action_space, device="cpu",
                                          n_envs=2, seed=2, alpha=alpha, eps=1e-3, level_floors=floors)
    truth = fill(buffer, venv, n_steps=n_steps)
    return buffer, truth


def test_new_transitions_get_max_priority() -> None:
    buffer, _ = _filled_per(alpha=0.6, n_steps=5)
    np.testing.assert_array_equal(buffer.tree.priorities[:10], np.ones(10))
    buffer.update_priorities(np.array([0, 3]), np.array([-4.0, 1.0]))
    top = (4.0 + 1e-3) ** 0.6
    assert buffer.max_priority == pytest.approx(top, rel=1e-12)
    env = WindowedFakeEnv(9, window=3)
    reset = {k: np.stack([np.stack([v] * 3)] * 2) for k, v in env.frame(0, 0).items()}  # a new episode
    nxt = {k: np.concatenate([v[:, 1:], np.stack([env.frame(0, 1)[k]] * 2)[:, None]], axis=1)
           for k, v in reset.items()}
    buffer.add(reset, nxt, np.zeros((2, 2)), np.zeros(2), np.zeros(2, dtype=bool), [{}, {}])
    np.testing.assert_allclose(buffer.tree[np.array([10, 11])], [top, top], rtol=1e-12)


def test_sampling_frequency_proportional_to_td_priority() -> None:
    buffer, _ = _filled_per(alpha=0.7)
    n = buffer.pos * buffer.n_envs
    rng = np.random.default_rng(0)
    td = rng.uniform(0.0, 2.0, n)
    buffer.update_priorities(np.arange(n), td)
    p = (np.abs(td) + 1e-3) ** 0.7  # hand-computed priorities
    counts = np.zeros(n)
    for _ in range(300):
        counts += np.bincount(buffer.sample(128).indices, minlength=n)
    assert stats.chisquare(counts, p / p.sum() * counts.sum()).pvalue > 1e-3


def test_importance_weights_by_hand() -> None:
    buffer, _ = _filled_per(alpha=1.0)
    n = buffer.pos * buffer.n_envs
    td = np.linspace(0.1, 3.0, n)
    buffer.update_priorities(np.arange(n), td)
    p = td + 1e-3
    P = p / p.sum()
    for beta in (0.0, 0.4, 1.0):
        data = buffer.sample(64, beta=beta)
        w_all = (n * P) ** (-beta)
        expected = w_all[data.indices] / w_all.max()
        np.testing.assert_allclose(data.weights.numpy().ravel(), expected, rtol=1e-6)


def test_level_floors_applied() -> None:
    floors = (0.0, 2.0, 5.0)
    buffer, truth = _filled_per(alpha=1.0, floors=floors)
    idx = np.arange(buffer.pos * buffer.n_envs)
    levels = np.array([truth[(i // 2, i % 2)]["level"] for i in idx])
    assert set(levels) == {0, 1, 2}
    # New transitions entered with max(max priority 1, floor * initial mean 1).
    old = np.maximum(1.0, np.array(floors)[levels])
    np.testing.assert_array_equal(buffer.tree[idx], old)
    td = np.full(idx.size, 0.01)
    buffer.update_priorities(idx, td)
    raw = 0.01 + 1e-3
    # Importance-corrected estimate of the buffer mean TD priority, then one EMA step (rate 0.01) from 1.
    estimate = np.mean(raw * old.sum() / (idx.size * old))
    m = 1.0 + 0.01 * (estimate - 1.0)
    assert buffer.mean_priority == pytest.approx(m, rel=1e-12)
    expected = np.maximum(raw, np.array(floors)[levels] * m)
    np.testing.assert_allclose(buffer.tree[idx], expected, rtol=1e-12)


def test_priority_level_from_env_facts():
    """The paper's three levels from constructed infos: key event, rule-relevant step, ordinary step."""
    roles = np.array([0, 2], dtype=np.int8)
    assert priority_level({}, done=False) == 0
    assert priority_level({"roles": np.zeros(2, dtype=np.int8), "near_miss": False}, done=False) == 0
    assert priority_level({"roles": roles}, done=False) == 1
    assert priority_level({"near_miss": True}, done=False) == 1
    assert priority_level({}, done=True) == 2  # terminated: goal, collision or grounding
    assert priority_level({"roles": roles, "TimeLimit.truncated": True}, done=True) == 1  # a time-out is no event
    assert priority_level({"out_of_area": True}, done=True) == 0  # leaving the chart is not a key event
