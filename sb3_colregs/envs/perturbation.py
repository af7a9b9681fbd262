"""Observation perturbation for training and robustness tests (paper Sec. 3.6: training with sensor noise).

:class:`ObservationNoise` perturbs the kinematic node features of the real vessels (positions, velocities,
heading, speed, length: everything but the ``is_own`` / ``is_target`` flags and the padding) and the ego vector,
each feature by at most ``epsilon`` in the observation's own units (km for positions, 10 m/s for velocities: so
ε = 0.05 is 50 m and 0.5 m/s). Kinds:

- ``"gaussian"``: N(0, ε²) per feature; ``"uniform"``: U(−ε, ε) per feature. Sensor noise: each frame is perturbed
  once, when it enters the window, and keeps its noise while it slides through it (a window is never re-drawn).
- ``"worst_case"``: a bounded step δ = ε · sign(g) on the whole window every step (L∞ ball of radius ε, the fast
  gradient sign method of Goodfellow et al. 2015, used against RL agents by Pattanaik et al. 2018). ``g`` is
  ``gradient(obs)`` when a gradient function is given (e.g. :func:`sb3_colregs.training.adversary.critic_gradient`
  of a model: the direction that lowers the critic's value), else random signs (a bounded sign-random step).

All draws come from a child of the wrapped env's ``np_random`` spawned at each reset (``Generator.spawn``: the
parent's stream is left as it is), so the episode's seed governs the noise and the perturbed env's world,
traffic and sensors draw exactly what the unperturbed one's do.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from sb3_colregs.envs.graph_features import IDX, N_NODE_FEATURES

__all__ = ["NOISE_KINDS", "ObservationNoise"]

#: Values of ``ObservationNoise(kind=...)``.
NOISE_KINDS: tuple[str, ...] = ("gaussian", "uniform", "worst_case")
#: Node columns that are perturbed (the kinematics; not the own/target flags).
NODE_COLUMNS: np.ndarray = np.array([i for i in range(N_NODE_FEATURES) if i not in (IDX["is_own"], IDX["is_target"])])


class ObservationNoise(gym.ObservationWrapper):
    """Bounded random or worst-case perturbation of the ColregsNav observation; see the module docstring.

    :param env: a ColregsNav env (or a wrapper of it) with the Dict observation.
    :param epsilon: the bound (σ for ``"gaussian"``), in observation units, >= 0.
    :param kind: one of :data:`NOISE_KINDS`.
    :param gradient: for ``"worst_case"``: obs → dict of arrays shaped like ``nodes`` and ``ego`` (the ascent
        direction of the attacker's objective); None: random signs.
    """

    def __init__(self, env: gym.Env, epsilon: float, kind: str = "gaussian",
                 gradient: Callable[[dict[str, np.ndarray]], dict[str, np.ndarray]] | None = None) -> None:
        super().__init__(env)
        if not (isinstance(epsilon, (int, float)) and np.isfinite(epsilon) and epsilon >= 0):
            raise ValueError(f"epsilon: must be a finite number >= 0, got {epsilon!r}")
        if kind not in NOISE_KINDS:
            raise ValueError(f"kind: must be one of {NOISE_KINDS}, got {kind!r}")
        if gradient is not None and kind != "worst_case":
            raise ValueError("gradient: only with kind='worst_case'")
        space = env.observation_space
        if not (isinstance(space, gym.spaces.Dict) and {"nodes", "mask", "ego"} <= set(space.spaces)):
            raise ValueError("env: needs the ColregsNav Dict observation (nodes, mask, ego); wrap before flattening")
        self.epsilon, self.kind, self.gradient = float(epsilon), kind, gradient
        self._window: dict[str, np.ndarray] | None = None
        self._rng = np.random.default_rng(0)  # replaced at every reset

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self._window = None
        obs, info = self.env.reset(seed=seed, options=options)
        self._rng = self.env.unwrapped.np_random.spawn(1)[0]
        return self.observation(obs), info

    def _draw(self, shape: tuple[int, ...]) -> np.ndarray:
        rng = self._rng
        if self.kind == "gaussian":
            return self.epsilon * rng.standard_normal(shape)
        if self.kind == "uniform":
            return rng.uniform(-self.epsilon, self.epsilon, shape)
        return self.epsilon * np.where(rng.random(shape) < 0.5, -1.0, 1.0)

    def _frame_noise(self, nodes: np.ndarray, mask: np.ndarray, ego: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Perturbed copies of one frame's nodes (N, F) and ego (F_ego,)."""
        n_out = nodes.copy()
        real = np.flatnonzero(mask > 0)
        n_out[np.ix_(real, NODE_COLUMNS)] += self._draw((real.size, NODE_COLUMNS.size)).astype(np.float32)
        return n_out, ego + self._draw(ego.shape).astype(np.float32)

    def observation(self, observation: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        if self.epsilon == 0.0:
            return observation
        if self.kind == "worst_case":
            return self._worst_case(observation)
        nodes, mask, ego = observation["nodes"], observation["mask"], observation["ego"]
        if self._window is None:  # reset: k copies of the first frame, perturbed once
            n0, e0 = self._frame_noise(nodes[-1], mask[-1], ego[-1])
            self._window = {"nodes": np.repeat(n0[None], nodes.shape[0], 0),
                            "ego": np.repeat(e0[None], ego.shape[0], 0)}
        else:
            n1, e1 = self._frame_noise(nodes[-1], mask[-1], ego[-1])
            self._window = {"nodes": np.concatenate((self._window["nodes"][1:], n1[None])),
                            "ego": np.concatenate((self._window["ego"][1:], e1[None]))}
        out = dict(observation)
        out["nodes"], out["ego"] = self._window["nodes"].copy(), self._window["ego"].copy()
        return out

    def _worst_case(self, observation: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        out = dict(observation)
        nodes, mask, ego = observation["nodes"], observation["mask"], observation["ego"]
        if self.gradient is not None:
            g = self.gradient(observation)
            d_nodes = self.epsilon * np.sign(np.asarray(g["nodes"], dtype=np.float64))
            d_ego = self.epsilon * np.sign(np.asarray(g["ego"], dtype=np.float64))
        else:
            d_nodes, d_ego = self._draw(nodes.shape), self._draw(ego.shape)
        keep = np.zeros(nodes.shape, dtype=bool)
        keep[..., NODE_COLUMNS] = True
        keep &= mask[..., None] > 0
        out["nodes"] = (nodes + np.where(keep, d_nodes, 0.0)).astype(np.float32)
        out["ego"] = (ego + d_ego).astype(np.float32)
        return out
