"""DAgger: cloning the demonstrator on the states the cloned actor visits (Ross, Gordon & Bagnell 2011).

Why: behaviour cloning fits the demonstrator's actions on the demonstrator's states only. Once the cloned actor
drifts (a heading error, a late turn), it is in states the demonstrations never showed, its errors compound, and
on the role-aware stack that is exactly how the cloned TE-SAC fails Rule 17: it weaves while it should stand on
(docs/results.md, "TE-SAC on the role-aware stack"). DAgger rolls out the current actor, asks the demonstrator what it
would have done in every visited state, adds those labelled states to the cloning data, and clones again.

Round ``i`` (1 … R) runs ``episodes`` episodes with the mixture policy of the paper: each step executes the
demonstrator's action with probability β_i = ``beta`` ** i, else the actor's deterministic action (round 0 is the
ordinary demonstrations, β = 1), plus the same Gaussian action noise as the demonstrations; the demonstrator labels
every step, whoever drove it. The labelled dataset is the union of the demonstration buffer and every round's
labelled buffer (:class:`BufferUnion`, sampled in proportion to the sizes), so that after DAgger the actor
regulariser of ``bc_alpha`` pulls towards the demonstrator on the learner's own states too. The executed
transitions (true actions, true rewards) also go into the replay buffer: they are ordinary experience, and they
show the critic warm-up the cloned actor's own state distribution.

The rollouts run in this process, in one env (the actor is here), column after column for a replay buffer of
several env columns. Their reset seeds continue after the demonstrations': round ``i`` uses
``seed + i * episodes …``, with the noise generator of each column seeded from ``seed + i * episodes`` as well.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.type_aliases import DictReplayBufferSamples

from sb3_colregs.tesac.buffers import FrameReplayBuffer
from sb3_colregs.tesac.demonstrations import Demonstrator, add_columns, collect_demonstrations, pretrain_actor

__all__ = ["BufferUnion", "DAggerRound", "aggregate_and_clone", "dagger"]


class BufferUnion:
    """Sample several replay buffers as one: each draw picks a buffer with probability proportional to its size.

    :param buffers: the buffers (each with ``size()`` and ``sample(batch_size, env)`` returning
        ``DictReplayBufferSamples``).
    :param seed: seed of the generator that splits a batch between the buffers.
    """

    def __init__(self, buffers: Sequence[Any], seed: int | None = None) -> None:
        if not buffers:
            raise ValueError("BufferUnion needs at least one buffer")
        self.buffers = list(buffers)
        self._rng = np.random.default_rng(seed)

    @property
    def device(self) -> Any:
        """:return: the device of the first buffer's samples."""
        return self.buffers[0].device

    @device.setter
    def device(self, device: Any) -> None:
        # A resumed run moves its demonstrations to the model's device (training.resume).
        for b in self.buffers:
            b.device = device

    def size(self) -> int:
        """:return: rows over all buffers (SB3's ``size()``: transitions per env column)."""
        return sum(int(b.size()) for b in self.buffers)

    def sample(self, batch_size: int, env: Any = None) -> DictReplayBufferSamples:
        """:param batch_size: transitions in all. :param env: the ``VecNormalize`` wrapper, if any.
        :return: the concatenated samples (in buffer order)."""
        sizes = np.array([b.size() for b in self.buffers], dtype=np.float64)
        if sizes.sum() <= 0:
            raise ValueError("BufferUnion.sample: every buffer is empty")
        counts = self._rng.multinomial(batch_size, sizes / sizes.sum())
        parts = [b.sample(int(c), env=env) for b, c in zip(self.buffers, counts) if c > 0]
        if len(parts) == 1:
            return parts[0]
        return DictReplayBufferSamples(
            observations={k: th.cat([p.observations[k] for p in parts]) for k in parts[0].observations},
            actions=th.cat([p.actions for p in parts]),
            next_observations={k: th.cat([p.next_observations[k] for p in parts])
                               for k in parts[0].next_observations},
            dones=th.cat([p.dones for p in parts]),
            rewards=th.cat([p.rewards for p in parts]),
        )


@dataclass(frozen=True)
class DAggerRound:
    """What one DAgger round did.

    :param round: 1 … R.
    :param beta: probability of executing the demonstrator's action at a step.
    :param episodes: complete episodes rolled out (the rows may include a cut filling episode).
    :param transitions: labelled transitions added (over all columns).
    :param success_rate: of the complete episodes.
    :param learner_share: share of the steps whose executed action was the actor's (the rest: demonstrator's).
    :param label_gap: mean |actor action − label| over the steps the actor drove, per action component.
    :param bc_loss_last: cloning loss at the end of the round's cloning (mean of the last 50 steps).
    """

    round: int
    beta: float
    episodes: int
    transitions: int
    success_rate: float
    learner_share: float
    label_gap: tuple[float, float]
    bc_loss_last: float


def dagger(
    model: Any, env: Any, demonstrator: Demonstrator, n_rounds: int, episodes: int, seed: int, bc_steps: int,
    beta: float = 0.5, rudder_noise: float = 0.1, speed_noise: float = 0.2, batch_size: int | None = None,
    bc_loss: str = "nll",
) -> list[DAggerRound]:
    """Run ``n_rounds`` DAgger rounds on ``model``'s actor (module docstring); sets ``model.demo_buffer`` to the
    union of the demonstrations and every round's labelled data.

    :param model: a TESAC model whose buffer was seeded by :func:`~.demonstrations.seed_replay_buffer` (it has a
        ``demo_buffer``) and whose actor was cloned.
    :param env: one ColregsNav env (not a VecEnv: the actor drives it from this process).
    :param demonstrator: labels every visited state (``reset(env)``, ``act(env, obs)``).
    :param n_rounds: rounds (>= 1).
    :param episodes: episodes per round (>= 1).
    :param seed: first reset seed of round 1 (round ``i`` starts at ``seed + (i − 1) * episodes``).
    :param bc_steps: cloning steps on the aggregated data after each round (>= 1).
    :param beta: β of round 1; round ``i`` uses ``beta ** i``, in [0, 1).
    :param rudder_noise: σ of the rudder noise on the executed actions.
    :param speed_noise: σ of the speed noise.
    :param batch_size: cloning minibatch (default the model's).
    :param bc_loss: the cloning loss, ``"nll"`` or ``"mse"`` (:func:`~.demonstrations.pretrain_actor`).
    :return: one :class:`DAggerRound` per round.
    """
    if n_rounds < 1 or episodes < 1 or bc_steps < 1:
        raise ValueError(f"dagger needs n_rounds, episodes and bc_steps >= 1, got {n_rounds}, {episodes}, {bc_steps}")
    if not 0.0 <= beta < 1.0:
        raise ValueError(f"dagger beta must be in [0, 1), got {beta!r}")
    if getattr(model, "demo_buffer", None) is None or model.replay_buffer is None:
        raise ValueError("dagger needs a model seeded with demonstrations (seed_replay_buffer) first")
    buffer = model.replay_buffer
    n = int(getattr(buffer, "n_envs", 1))
    batch = int(batch_size or model.batch_size)
    parts: list[Any] = list(model.demo_buffer.buffers) if isinstance(model.demo_buffer, BufferUnion) else [
        model.demo_buffer]

    def learner(obs: dict[str, np.ndarray]) -> np.ndarray:
        action, _ = model.predict(obs, deterministic=True)
        return action

    out = []
    for i in range(1, n_rounds + 1):
        b = float(beta) ** i
        first = seed + (i - 1) * episodes
        columns = collect_demonstrations(env, episodes, first, rudder_noise, speed_noise, demonstrator,
                                         learner=learner, expert_prob=b, n_columns=n)
        transitions, losses, share, gap = aggregate_and_clone(model, columns, parts, first, bc_steps, batch, bc_loss)
        own = [e for col in columns for e in col.episodes if e.seed < first + episodes]
        out.append(DAggerRound(
            round=i, beta=b, episodes=len(own), transitions=transitions,
            success_rate=sum(e.success for e in own) / max(len(own), 1), learner_share=share,
            label_gap=gap, bc_loss_last=float(np.mean(losses[-50:]))))
    return out


def aggregate_and_clone(
    model: Any, columns: Sequence[Any], parts: list[Any], seed: int, bc_steps: int, batch_size: int, bc_loss: str,
) -> tuple[int, list[float], float, tuple[float, float]]:
    """One DAgger round's aggregation (shared by the single-ship and the team DAgger): store the round's executed
    transitions in the replay buffer and its labelled states in a new buffer, append that to ``parts``, make
    ``model.demo_buffer`` their union and clone the actor on it.

    :param model: the TESAC model (its ``replay_buffer`` has one column per demonstration column).
    :param columns: the round's demonstration columns (``learner_actions`` NaN where the expert drove).
    :param parts: the labelled buffers so far (demonstrations first); the new one is appended in place.
    :param seed: the round's first reset seed (seeds the new buffer and the union's sampler).
    :param bc_steps: cloning steps.
    :param batch_size: cloning minibatch.
    :param bc_loss: ``"nll"`` or ``"mse"``.
    :return: (transitions stored, cloning losses, the actor's share of the steps, mean |actor − label| of rudder
        and speed on the steps the actor drove, measured before this round's cloning).
    """
    buffer = model.replay_buffer
    n = int(getattr(buffer, "n_envs", 1))
    rows = columns[0].n_steps
    labelled = FrameReplayBuffer(rows * n, buffer.observation_space, buffer.action_space, device=buffer.device,
                                 n_envs=n, seed=seed)
    add_columns(model, columns, [buffer], labelled_buffers=[labelled])
    parts.append(labelled)
    model.demo_buffer = BufferUnion(parts, seed=seed)
    losses = pretrain_actor(model, bc_steps, batch_size=batch_size, buffer=model.demo_buffer, loss=bc_loss)
    proposed = np.concatenate([e.learner_actions for col in columns for e in col.episodes])
    labels = np.concatenate([e.labels for col in columns for e in col.episodes])
    mask = ~np.isnan(proposed[:, 0])
    gap = np.abs(proposed[mask] - labels[mask]).mean(axis=0) if mask.any() else np.full(2, np.nan)
    return rows * n, losses, float(mask.mean()), (float(gap[0]), float(gap[1]))
