"""Replay buffers for windowed ``Dict`` observations that store every frame once.

The env (``docs/design.md`` "Observation") returns a ``Dict`` whose every key has a leading window axis of k frames,
oldest first; at reset the window holds k copies of the first frame and each step it slides by one. Stored
whole, as SB3's :class:`~stable_baselines3.common.buffers.DictReplayBuffer` does, each transition costs 2k
frames (``obs`` and ``next_obs``). Here each transition stores two frames: the newest frame of ``obs`` and the
newest frame of ``next_obs`` (the latter is what makes terminal observations, which the next transition never
sees, and the most recent transition samplable without looking at a neighbour slot). The k-windows are
rebuilt at sample time with the env's padding rule: the window of step t of an episode is the newest frames of
steps ``max(0, t - k + 1) .. t``, the first frame repeated on the left.

How a transition is linked to its episode: at :meth:`FrameReplayBuffer.add` an env's ``obs`` continues the
previous transition of that env when that transition was not ``done`` and its ``next_obs`` window equals this
``obs`` window bit for bit; then its step-in-episode index is the previous one + 1. Otherwise it starts a new
chain with index 0 and must be a reset window (all k frames equal), else ``ValueError``: the frames before it
are unknown to the buffer. ``add`` also checks the slide (``next_obs[:-1] == obs[1:]``). Under these checks a
rebuilt window equals the env's window exactly.

Circular overwrite: a transition whose window needs a slot that has been overwritten by a newer transition
(the oldest ``k - 1`` slots of an env, when their episode started before them) is never sampled (uniform
buffer: rejected; prioritized buffer: its priority is set to 0 as soon as the slot it needs is overwritten).
Windows are never completed from another episode or from overwritten slots.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import BaseBuffer, DictReplayBuffer
from stable_baselines3.common.type_aliases import DictReplayBufferSamples, TensorDict
from stable_baselines3.common.vec_env import VecNormalize

from sb3_colregs.tesac.sum_tree import SumTree

N_PER_LEVELS = 3
#: Default priority floors per level, as multiples of the running mean TD priority (see
#: :class:`PrioritizedFrameReplayBuffer`): normal steps have no floor (plain PER), rule-relevant steps are
#: replayed at least twice as often as an average transition, key events at least five times.
DEFAULT_LEVEL_FLOORS: tuple[float, float, float] = (0.0, 2.0, 5.0)


def priority_level(info: Mapping[str, Any], done: bool) -> int:
    """The paper's replay priority level of a step, from the facts a ColregsNav env reports in ``info``.

    2 (key event): the episode *terminated* here (goal, collision or grounding; not a time-limit truncation,
    which SB3 marks ``info["TimeLimit.truncated"]``, and not leaving the chart, ``info["out_of_area"]``, a failed
    mission with nothing to learn about the rules). 1 (rule-relevant): some target has a latched COLREGs role
    (``info["roles"]``) or is inside the near-miss range (``info["near_miss"]``). 0 otherwise, also for any env
    that reports none of these keys (plain PER).

    :param info: the step's info dict.
    :param done: the vector env's done flag of the step.
    :return: 0, 1 or 2.
    """
    terminated = bool(done) and not info.get("TimeLimit.truncated", False)
    if terminated and not info.get("out_of_area", False):
        return 2
    roles = info.get("roles")
    if info.get("near_miss", False) or (roles is not None and np.any(roles)):
        return 1
    return 0


class PrioritizedDictReplayBufferSamples(NamedTuple):
    """:class:`~stable_baselines3.common.type_aliases.DictReplayBufferSamples` plus the PER fields.

    ``weights`` (B, 1) are the normalised importance-sampling weights, ``indices`` (B,) the flat slot indices
    (``pos * n_envs + env``) to pass back to :meth:`PrioritizedFrameReplayBuffer.update_priorities`.
    """

    observations: TensorDict
    actions: th.Tensor
    next_observations: TensorDict
    dones: th.Tensor
    rewards: th.Tensor
    discounts: th.Tensor | None = None
    weights: th.Tensor | None = None
    indices: np.ndarray | None = None


def _window_length(observation_space: spaces.Space) -> int:
    if not isinstance(observation_space, spaces.Dict):
        raise ValueError(f"observation_space must be a spaces.Dict of windowed Boxes, got {observation_space}")
    lengths = set()
    for key, space in observation_space.spaces.items():
        if not isinstance(space, spaces.Box) or len(space.shape) < 1:
            raise ValueError(f"observation_space[{key!r}] must be a Box with a leading window axis, got {space}")
        lengths.add(space.shape[0])
    if len(lengths) != 1:
        raise ValueError(f"all observation keys must share the window length (leading axis), got {lengths}")
    return int(lengths.pop())


class FrameReplayBuffer(DictReplayBuffer):
    """Uniform replay buffer for windowed ``Dict`` observations, two frames per transition.

    Same constructor, :meth:`add` and :meth:`sample` as SB3's ``DictReplayBuffer`` (so it plugs into any
    off-policy algorithm through ``replay_buffer_class``). Storage per key ``frames[key]`` and
    ``next_frames[key]``, shape ``(buffer_size, n_envs, *frame_shape)``, plus the step-in-episode index.

    :param buffer_size: max number of transitions (over all envs, as in SB3).
    :param observation_space: ``Dict`` of Boxes sharing a leading window axis k.
    :param action_space: action space.
    :param device: torch device of the sampled tensors.
    :param n_envs: number of parallel envs.
    :param optimize_memory_usage: not supported (must be False; frames are already deduplicated).
    :param handle_timeout_termination: as in SB3: time-limit truncations (``info["TimeLimit.truncated"]``)
        are not treated as terminal when sampling.
    :param seed: seed of the buffer's own ``numpy.random.Generator`` (None: fresh entropy).
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Dict,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        seed: int | None = None,
    ) -> None:
        if optimize_memory_usage:
            raise ValueError(
                f"{type(self).__name__} does not support optimize_memory_usage=True: it already stores each "
                "frame once; pass optimize_memory_usage=False"
            )
        if int(buffer_size) != buffer_size or buffer_size < 1:
            raise ValueError(f"buffer_size must be an integer >= 1, got {buffer_size!r}")
        self.window = _window_length(observation_space)
        # Skip DictReplayBuffer.__init__: it would allocate the full windows this class exists to avoid.
        BaseBuffer.__init__(self, buffer_size, observation_space, action_space, device, n_envs=n_envs)
        self.buffer_size = max(int(buffer_size) // n_envs, 1)
        self.optimize_memory_usage = False
        self.handle_timeout_termination = handle_timeout_termination
        self.frame_shapes = {key: tuple(shape[1:]) for key, shape in self.obs_shape.items()}
        shape = (self.buffer_size, self.n_envs)
        self.frames = {
            key: np.zeros((*shape, *fs), dtype=observation_space[key].dtype) for key, fs in self.frame_shapes.items()
        }
        self.next_frames = {key: np.zeros_like(arr) for key, arr in self.frames.items()}
        self.episode_steps = np.zeros(shape, dtype=np.int64)
        self.actions = np.zeros((*shape, self.action_dim), dtype=self._maybe_cast_dtype(action_space.dtype))
        self.rewards = np.zeros(shape, dtype=np.float32)
        self.dones = np.zeros(shape, dtype=np.float32)
        self.timeouts = np.zeros(shape, dtype=np.float32)
        self.rng = np.random.default_rng(seed)
        self._reset_chains()

    # ------------------------------------------------------------------ storage
    @property
    def frame_nbytes(self) -> int:
        """:return: bytes of one frame (all keys)."""
        return sum(int(np.prod(fs, dtype=np.int64)) * arr.itemsize for fs, arr in
                   zip(self.frame_shapes.values(), self.frames.values()))

    @property
    def observation_nbytes(self) -> int:
        """:return: bytes of the observation storage (``frames`` and ``next_frames``)."""
        return sum(a.nbytes for a in self.frames.values()) + sum(a.nbytes for a in self.next_frames.values())

    def _reset_chains(self) -> None:
        self._last_next = {
            key: np.zeros((self.n_envs, *shape), dtype=self.observation_space[key].dtype)
            for key, shape in self.obs_shape.items()
        }
        self._has_last = np.zeros(self.n_envs, dtype=bool)
        self._last_done = np.zeros(self.n_envs, dtype=bool)
        self._last_step = np.zeros(self.n_envs, dtype=np.int64)

    def reset(self) -> None:
        """Empty the buffer (the next ``obs`` of every env must then be a reset window)."""
        super().reset()
        self._reset_chains()

    def add(  # type: ignore[override]
        self,
        obs: dict[str, np.ndarray],
        next_obs: dict[str, np.ndarray],
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        """Store one transition per env.

        :param obs: windows before the step, per key (n_envs, k, ...).
        :param next_obs: windows after the step (the terminal observation where ``done``).
        :param action: actions (n_envs, action_dim).
        :param reward: rewards (n_envs,).
        :param done: episode ends (terminated or truncated) (n_envs,).
        :param infos: per-env info dicts (``TimeLimit.truncated``).
        """
        n = self.n_envs
        obs_w = {key: np.asarray(obs[key]).reshape((n, *shape)) for key, shape in self.obs_shape.items()}
        next_w = {key: np.asarray(next_obs[key]).reshape((n, *shape)) for key, shape in self.obs_shape.items()}
        cont = self._has_last & ~self._last_done
        for key in self.obs_shape:
            if not np.array_equal(next_w[key][:, :-1], obs_w[key][:, 1:]):
                raise ValueError(
                    f"next_obs[{key!r}] is not obs[{key!r}] slid by one frame: the observation window must drop "
                    "its oldest frame and append the new one each step (docs/design.md, Observation)"
                )
            axes = tuple(range(1, obs_w[key].ndim))
            cont &= np.all(obs_w[key] == self._last_next[key], axis=axes)
        new = ~cont
        if np.any(new):
            for key in self.obs_shape:
                starts = obs_w[key][new]
                if not np.all(starts == starts[:, -1:]):
                    raise ValueError(
                        f"obs[{key!r}] of env(s) {np.flatnonzero(new).tolist()} neither continues the previous "
                        "transition of that env nor is a reset window (k copies of one frame): the buffer does "
                        "not hold the frames before it (e.g. a mid-episode start after reset()/a new buffer; "
                        "reset the env first) or the observation contains NaN"
                    )
        steps = np.where(cont, self._last_step + 1, 0)
        for key in self.obs_shape:
            self.frames[key][self.pos] = obs_w[key][:, -1]
            self.next_frames[key][self.pos] = next_w[key][:, -1]
            self._last_next[key][...] = next_w[key]
        self.episode_steps[self.pos] = steps
        self.actions[self.pos] = np.asarray(action).reshape((n, self.action_dim))
        self.rewards[self.pos] = np.asarray(reward)
        done = np.asarray(done, dtype=bool).reshape(n)
        self.dones[self.pos] = done
        if self.handle_timeout_termination:
            self.timeouts[self.pos] = [info.get("TimeLimit.truncated", False) for info in infos]
        self._has_last[:] = True
        self._last_done[:] = done
        self._last_step[:] = steps
        self._after_write(infos)
        self.pos += 1
        if self.pos == self.buffer_size:
            self.full = True
            self.pos = 0

    def _after_write(self, infos: list[dict[str, Any]]) -> None:
        """Hook run after slot ``self.pos`` has been written and before ``pos`` advances."""

    # ------------------------------------------------------------------ windows
    def is_valid(self, batch_inds: np.ndarray, env_indices: np.ndarray) -> np.ndarray:
        """Whether the windows of the given transitions can be rebuilt from stored, non-overwritten frames.

        A transition at slot b with step index s needs slots ``b - min(s, k - 1) .. b``; with the buffer full
        its age is ``(pos - 1 - b) mod buffer_size`` and that range is intact iff
        ``age + min(s, k - 1) <= buffer_size - 1``.

        :param batch_inds: slot (position) indices.
        :param env_indices: env indices.
        :return: boolean array.
        """
        batch_inds = np.asarray(batch_inds, dtype=np.int64)
        env_indices = np.asarray(env_indices, dtype=np.int64)
        if not self.full:
            return batch_inds < self.pos
        back = np.minimum(self.episode_steps[batch_inds, env_indices], self.window - 1)
        age = (self.pos - 1 - batch_inds) % self.buffer_size
        return age + back <= self.buffer_size - 1

    def windows(
        self, batch_inds: np.ndarray, env_indices: np.ndarray
    ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """Rebuild the ``obs`` and ``next_obs`` windows of the given transitions (unnormalised numpy).

        :param batch_inds: slot indices (B,).
        :param env_indices: env indices (B,).
        :return: ``(obs, next_obs)``, per key (B, k, ...).
        """
        batch_inds = np.asarray(batch_inds, dtype=np.int64)
        env_indices = np.asarray(env_indices, dtype=np.int64)
        if not np.all(self.is_valid(batch_inds, env_indices)):
            raise ValueError("some requested transitions are not stored or their window was overwritten")
        k = self.window
        back = np.minimum(self.episode_steps[batch_inds, env_indices], k - 1)
        # Frame j (oldest first) of the window of step s is the newest frame of step s - min(s, k - 1 - j).
        offsets = np.minimum(back[:, None], np.arange(k - 1, -1, -1)[None, :])
        slots = (batch_inds[:, None] - offsets) % self.buffer_size
        envs = env_indices[:, None]
        obs: dict[str, np.ndarray] = {}
        next_obs: dict[str, np.ndarray] = {}
        for key, frames in self.frames.items():
            window = frames[slots, envs]
            nxt = np.empty_like(window)
            nxt[:, :-1] = window[:, 1:]
            nxt[:, -1] = self.next_frames[key][batch_inds, env_indices]
            obs[key] = window
            next_obs[key] = nxt
        return obs, next_obs

    def get_samples(
        self, batch_inds: np.ndarray, env_indices: np.ndarray, env: VecNormalize | None = None
    ) -> DictReplayBufferSamples:
        """The transitions at the given (slot, env) indices as SB3 samples (torch, normalised by ``env``).

        :param batch_inds: slot indices (B,).
        :param env_indices: env indices (B,).
        :param env: the ``VecNormalize`` wrapper, if any.
        :return: the samples.
        """
        obs, next_obs = self.windows(batch_inds, env_indices)
        obs_ = self._normalize_obs(obs, env)
        next_obs_ = self._normalize_obs(next_obs, env)
        assert isinstance(obs_, dict) and isinstance(next_obs_, dict)
        dones = self.dones[batch_inds, env_indices] * (1.0 - self.timeouts[batch_inds, env_indices])
        rewards = self._normalize_reward(self.rewards[batch_inds, env_indices].reshape(-1, 1), env)
        return DictReplayBufferSamples(
            observations={key: self.to_torch(v) for key, v in obs_.items()},
            actions=self.to_torch(self.actions[batch_inds, env_indices]),
            next_observations={key: self.to_torch(v) for key, v in next_obs_.items()},
            dones=self.to_torch(dones).reshape(-1, 1),
            rewards=self.to_torch(rewards),
        )

    def _get_samples(  # type: ignore[override]
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> DictReplayBufferSamples:
        env_indices = self.rng.integers(0, self.n_envs, size=len(batch_inds))
        return self.get_samples(batch_inds, env_indices, env)

    def _sample_uniform(self, batch_size: int) -> tuple[np.ndarray, np.ndarray]:
        upper = self.size()
        if upper == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        b = self.rng.integers(0, upper, size=batch_size)
        e = self.rng.integers(0, self.n_envs, size=batch_size)
        bad = ~self.is_valid(b, e)
        if np.any(bad):  # rejection: at most k - 1 slots per env are unsamplable
            b[bad] = self.rng.integers(0, upper, size=int(bad.sum()))
            e[bad] = self.rng.integers(0, self.n_envs, size=int(bad.sum()))
            bad = ~self.is_valid(b, e)
        if np.any(bad):  # tiny buffers: draw exactly among the samplable ones
            grid_b, grid_e = np.meshgrid(np.arange(upper), np.arange(self.n_envs), indexing="ij")
            ok = self.is_valid(grid_b.ravel(), grid_e.ravel())
            if not np.any(ok):
                raise ValueError("no stored transition has a complete window (buffer_size too small?)")
            pick = self.rng.choice(np.flatnonzero(ok), size=int(bad.sum()))
            b[bad], e[bad] = grid_b.ravel()[pick], grid_e.ravel()[pick]
        return b, e

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> DictReplayBufferSamples:  # type: ignore[override]
        """Uniform sample over the stored transitions whose window is complete.

        :param batch_size: number of transitions.
        :param env: the ``VecNormalize`` wrapper, if any.
        :return: the samples (windows of k frames, as the env emitted them).
        """
        b, e = self._sample_uniform(batch_size)
        return self.get_samples(b, e, env)


def validate_per_params(
    alpha: float, beta: float, eps: float, level_floors: tuple[float, ...], prefix: str = ""
) -> None:
    """Raise ``ValueError`` naming the parameter when a PER hyper-parameter is out of range.

    :param alpha: priority exponent, in [0, 1].
    :param beta: importance-sampling exponent, in [0, 1].
    :param eps: priority offset, finite and > 0.
    :param level_floors: 3 finite floors >= 0 (levels 0, 1, 2).
    :param prefix: prepended to the parameter names in messages (``"per_"`` for TESAC).
    """
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"{prefix}alpha must be in [0, 1], got {alpha!r}")
    if not 0.0 <= beta <= 1.0:
        raise ValueError(f"{prefix}beta{'0' if prefix else ''} must be in [0, 1], got {beta!r}")
    if not (np.isfinite(eps) and eps > 0.0):
        raise ValueError(f"{prefix}eps must be finite and > 0, got {eps!r}")
    floors = tuple(level_floors)
    if len(floors) != N_PER_LEVELS or not all(np.isfinite(f) and f >= 0.0 for f in floors):
        raise ValueError(
            f"{prefix}level_floors must be {N_PER_LEVELS} finite values >= 0 (levels 0, 1, 2), got {level_floors!r}"
        )


class PrioritizedFrameReplayBuffer(FrameReplayBuffer):
    """:class:`FrameReplayBuffer` with proportional prioritized replay (Schaul et al., ICLR 2016).

    A :class:`~sb3_colregs.tesac.sum_tree.SumTree` over the ``buffer_size * n_envs`` (slot, env) pairs holds
    ``p = max((|δ| + ε)^α, floor[level] · m)``; sampling is stratified proportional, ``P(i) = p_i / Σ p``, and the
    importance-sampling weights are ``w_i = (N·P(i))^(−β) / max_j w_j = (p_i / p_min)^(−β)`` with the maximum
    over all samplable transitions (as OpenAI baselines; independent of the batch). New transitions get the
    largest priority set so far (initially 1), raised to their floor.

    Priority levels (the paper's three-level PER, :func:`priority_level` of each step): ``floor[level] · m``
    where ``m`` is a running mean of the TD priorities ``(|δ| + ε)^α`` over the buffer (initially 1; updated
    at each :meth:`update_priorities` as an exponential moving average, rate :attr:`MEAN_RATE`, of the batch
    estimate ``mean_i((|δ_i| + ε)^α · Σp / (N·p_i))``, which is importance-corrected so that it estimates the
    buffer mean rather than the priority-weighted one). ``m`` excludes the floors on purpose: floors relative
    to a mean that contains them would feed back and grow without bound when many steps are rule-relevant.

    :param alpha: priority exponent α (0 = uniform).
    :param beta: initial importance-sampling exponent β (TESAC anneals :attr:`beta` to 1).
    :param eps: ε, keeps zero-error transitions samplable.
    :param level_floors: floors (levels 0, 1, 2) as multiples of ``m``; default ``(0, 2, 5)``.
    Other parameters as :class:`FrameReplayBuffer`.
    """

    #: EMA rate of the running mean TD priority ``m`` per update call.
    MEAN_RATE = 0.01

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Dict,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        seed: int | None = None,
        alpha: float = 0.6,
        beta: float = 0.4,
        eps: float = 1e-6,
        level_floors: tuple[float, float, float] = DEFAULT_LEVEL_FLOORS,
    ) -> None:
        validate_per_params(alpha, beta, eps, level_floors)
        super().__init__(
            buffer_size, observation_space, action_space, device, n_envs, optimize_memory_usage,
            handle_timeout_termination, seed,
        )
        self.alpha = float(alpha)
        self.beta = float(beta)
        self.eps = float(eps)
        self.level_floors = np.asarray(level_floors, dtype=np.float64)
        self.levels = np.zeros((self.buffer_size, self.n_envs), dtype=np.uint8)
        self._init_priorities()

    def _init_priorities(self) -> None:
        self.tree = SumTree(self.buffer_size * self.n_envs)
        self.max_priority = 1.0
        self.mean_priority = 1.0

    def reset(self) -> None:
        """Empty the buffer and its priorities."""
        super().reset()
        self._init_priorities()

    def add(  # type: ignore[override]
        self,
        obs: dict[str, np.ndarray],
        next_obs: dict[str, np.ndarray],
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        """Store one transition per env (see :meth:`FrameReplayBuffer.add`); :func:`priority_level` of each
        step's info and done flag sets its priority level."""
        levels = np.array([priority_level(info, d) for info, d in zip(infos, np.asarray(done).reshape(-1))],
                          dtype=np.uint8)
        self._pending_levels = levels  # validated before anything is written
        super().add(obs, next_obs, action, reward, done, infos)

    def _after_write(self, infos: list[dict[str, Any]]) -> None:
        levels = self._pending_levels
        self.levels[self.pos] = levels
        envs = np.arange(self.n_envs)
        leaves = [self.pos * self.n_envs + envs]
        values = [np.maximum(self.max_priority, self.level_floors[levels] * self.mean_priority)]
        if self.full or self.pos + 1 == self.buffer_size:
            # After this write the oldest slots are pos+1, pos+2, ... (mod buffer_size): slot pos+1+d keeps its
            # window only if it reaches back at most d steps; this write just overwrote what it needed otherwise.
            d = np.arange(min(self.window - 1, self.buffer_size))
            slots = (self.pos + 1 + d) % self.buffer_size
            back = np.minimum(self.episode_steps[slots], self.window - 1)
            lost = back > d[:, None]
            leaves.append((slots[:, None] * self.n_envs + envs)[lost])
            values.append(np.zeros(int(lost.sum())))
        self.tree.update(np.concatenate(leaves), np.concatenate(values))

    def sample(  # type: ignore[override]
        self, batch_size: int, env: VecNormalize | None = None, beta: float | None = None
    ) -> PrioritizedDictReplayBufferSamples:
        """Stratified proportional sample with importance-sampling weights.

        :param batch_size: number of transitions.
        :param env: the ``VecNormalize`` wrapper, if any.
        :param beta: IS exponent for this sample (default: :attr:`beta`).
        :return: the samples with ``weights`` (B, 1) and ``indices`` (B,).
        """
        beta = self.beta if beta is None else float(beta)
        if not 0.0 <= beta <= 1.0:
            raise ValueError(f"beta must be in [0, 1], got {beta!r}")
        if self.tree.total <= 0.0:
            raise ValueError("cannot sample: the replay buffer holds no samplable transition")
        leaves = self.tree.sample(batch_size, self.rng)
        batch_inds, env_indices = np.divmod(leaves, self.n_envs)
        weights = (self.tree[leaves] / self.tree.min) ** (-beta)
        samples = self.get_samples(batch_inds, env_indices, env)
        return PrioritizedDictReplayBufferSamples(
            *samples, weights=self.to_torch(weights.astype(np.float32).reshape(-1, 1)), indices=leaves
        )

    def update_priorities(self, indices: np.ndarray, td_errors: np.ndarray) -> None:
        """Set ``p = max((|δ| + ε)^α, floor[level] · m)`` for sampled transitions; call before the next ``add``.

        Transitions that became unsamplable (window overwritten) keep priority 0.

        :param indices: ``indices`` of a :meth:`sample` result (B,).
        :param td_errors: TD errors δ (B,), any sign.
        """
        indices = np.asarray(indices, dtype=np.int64).reshape(-1)
        td = np.abs(np.asarray(td_errors, dtype=np.float64).reshape(-1))
        if td.shape != indices.shape:
            raise ValueError(f"td_errors has {td.size} values for {indices.size} indices")
        if not np.all(np.isfinite(td)):
            raise ValueError("td_errors must be finite")
        raw = (td + self.eps) ** self.alpha
        old = self.tree[indices]
        batch_inds, env_indices = np.divmod(indices, self.n_envs)
        live = (old > 0.0) & self.is_valid(batch_inds, env_indices)
        if not np.any(live):
            return
        estimate = float(np.mean(raw[live] * self.tree.total / (self.tree.count * old[live])))
        self.mean_priority += self.MEAN_RATE * (estimate - self.mean_priority)
        floors = self.level_floors[self.levels[batch_inds[live], env_indices[live]]] * self.mean_priority
        priorities = np.maximum(raw[live], floors)
        self.tree.update(indices[live], priorities)
        self.max_priority = max(self.max_priority, float(priorities.max()))
