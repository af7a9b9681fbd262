"""The gradient of a worst-case observation perturbation against an SB3 actor-critic (FGSM, Sec. 3.6).

:func:`critic_gradient` returns the function that :class:`~sb3_colregs.envs.perturbation.ObservationNoise` calls
with ``kind="worst_case"``: for an observation o it gives g = −∇_o min_i Q_i(o, π(o)), the direction in which the
critics' value of the policy's own action falls fastest (Pattanaik et al. 2018, "Robust deep reinforcement
learning with adversarial attacks"); the wrapper steps ε · sign(g). The model's weights are not changed.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["critic_gradient"]


def critic_gradient(model: Any) -> Callable[[dict[str, np.ndarray]], dict[str, np.ndarray]]:
    """The attacker's ascent direction for ``model`` (an SB3 SAC/TESAC with ``actor`` and ``critic``).

    :param model: the model under attack.
    :return: obs (a single Dict observation) → ``{key: gradient}`` for every key of the model's observation.
    """
    import torch as th

    policy = model.policy

    def gradient(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        keys = list(policy.observation_space.spaces)
        x = {k: th.as_tensor(np.asarray(obs[k], dtype=np.float32)[None], device=policy.device).requires_grad_(True)
             for k in keys}
        with th.enable_grad():
            action = policy.actor(x, deterministic=True)
            q = th.min(th.cat(policy.critic(x, action), dim=1), dim=1).values.sum()
            grads = th.autograd.grad(q, [x[k] for k in keys], allow_unused=True)
        # A NaN entry (the derivative of a zero pairwise distance, √0, inside the edge features) gives no step.
        return {k: (np.zeros_like(np.asarray(obs[k], dtype=np.float64)) if g is None
                    else np.nan_to_num(-g[0].cpu().numpy(), nan=0.0))
                for k, g in zip(keys, grads)}

    return gradient
