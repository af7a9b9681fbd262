"""DAgger for team training: clone the heuristic on the states the cloned team visits (Ross, Gordon & Bagnell 2011).

Why: cloning a heuristic defender fits its actions on its own states only. The cloned team drifts from the first
steps (``zone_guard`` opens with a hard turn the clone makes late), reaches states the demonstrations never show,
and its errors compound: three cloned 2 v 2 teams did not beat random actions (docs/results.md, "Cloning a heuristic
defender"). DAgger rolls out the current shared actor for the whole learning team, asks the heuristic what it would
have done in every visited state, adds those labelled states to the cloning data and clones again — the
single-ship recipe's :mod:`sb3_colregs.tesac.dagger`, with a team of agents per env copy.

Round ``i`` (1 … R) runs ``episodes`` episodes over the copies; each agent's step executes the heuristic's action
with probability β_i = ``beta`` ** i and the actor's deterministic action otherwise (drawn per agent and step), no
noise; the heuristic labels every agent's every step. The cloning data is the union of the demonstration buffer
and every round's labelled buffer (:class:`~sb3_colregs.tesac.dagger.BufferUnion`), and the executed transitions
also go into the replay buffer as ordinary experience. Round ``i``'s reset seeds are ``seed + (i − 1) · stride``
on (:data:`ROUND_SEED_STRIDE`; episode ``j`` of the round: ``+ j``), the generators of its copies seeded from the
round's first seed; the opponents are picked from ``envs``' own source.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from sb3_colregs.teams_training.demonstrations import check_demo_heuristic, collect_team_demonstrations
from sb3_colregs.tesac.dagger import BufferUnion, DAggerRound, aggregate_and_clone

__all__ = ["ROUND_SEED_STRIDE", "team_dagger", "team_learner"]

#: Seed distance between the first episodes of two rounds (a round's filling episodes stay inside it).
ROUND_SEED_STRIDE = 10_000


def team_learner(model: Any) -> Any:
    """The deterministic policy of ``model`` for a whole learning team: one ``predict`` call for all agents.

    :param model: a model of the team's per-agent observation space (parameter sharing).
    :return: a :data:`~sb3_colregs.teams_training.demonstrations.TeamLearner`.
    """

    def act(obs: dict[str, dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        agents = list(obs)
        batch = {k: np.stack([obs[a][k] for a in agents]) for k in obs[agents[0]]}
        actions, _ = model.predict(batch, deterministic=True)
        return {a: actions[j] for j, a in enumerate(agents)}

    return act


def team_dagger(model: Any, envs: Sequence[Any], heuristic: str, n_rounds: int, episodes: int, seed: int,
                bc_steps: int, beta: float = 0.5, batch_size: int | None = None, bc_loss: str = "mse"
                ) -> list[DAggerRound]:
    """Run ``n_rounds`` DAgger rounds on ``model``'s shared actor (module docstring); sets ``model.demo_buffer`` to
    the union of the demonstrations and every round's labelled data.

    :param model: a TE-SAC model of a :class:`~sb3_colregs.teams_training.vec_env.TeamVecEnv` with ``len(envs)``
        copies, seeded with demonstrations (it has a ``demo_buffer``) and cloned.
    :param envs: one team env per copy, separate from the training envs (their opponents from a source).
    :param heuristic: the labelling heuristic, of the learning team's side (the demonstrator).
    :param n_rounds: rounds (>= 1).
    :param episodes: complete episodes per round (>= 1).
    :param seed: first reset seed of round 1.
    :param bc_steps: cloning steps on the aggregated data after each round (>= 1).
    :param beta: β of round 1; round ``i`` uses ``beta ** i``, in [0, 1).
    :param batch_size: cloning minibatch (default the model's).
    :param bc_loss: the cloning loss (:func:`~sb3_colregs.tesac.demonstrations.pretrain_actor`).
    :return: one :class:`~sb3_colregs.tesac.dagger.DAggerRound` per round; its ``success_rate`` is the learning
        team's win rate over the round's complete episodes.
    """
    for name, value in (("n_rounds", n_rounds), ("episodes", episodes), ("bc_steps", bc_steps)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"team_dagger: {name} must be an int >= 1, got {value!r}")
    if isinstance(beta, bool) or not isinstance(beta, (int, float)) or not 0.0 <= beta < 1.0:
        raise ValueError(f"team_dagger: beta must be in [0, 1), got {beta!r}")
    if getattr(model, "demo_buffer", None) is None or model.replay_buffer is None:
        raise ValueError("team_dagger needs a model seeded with demonstrations (seed_team_replay_buffer) first")
    team = envs[0].unwrapped
    check_demo_heuristic(heuristic, team.task, team.learning_team, option="heuristic")
    buffer = model.replay_buffer
    n = int(buffer.n_envs)
    if n != len(envs) * len(team.possible_agents):
        raise ValueError(f"team_dagger: the replay buffer has {n} columns, the {len(envs)} env copies "
                         f"{len(envs) * len(team.possible_agents)} agents")
    batch = int(batch_size or model.batch_size)
    parts: list[Any] = (list(model.demo_buffer.buffers) if isinstance(model.demo_buffer, BufferUnion)
                        else [model.demo_buffer])
    learner = team_learner(model)
    out = []
    for i in range(1, n_rounds + 1):
        b = float(beta) ** i
        first = seed + (i - 1) * ROUND_SEED_STRIDE
        columns, log = collect_team_demonstrations(envs, heuristic, episodes, first, learner=learner, expert_prob=b)
        transitions, losses, share, gap = aggregate_and_clone(model, columns, parts, first, bc_steps, batch, bc_loss)
        own = [e for e in log if not e["fill"]]
        out.append(DAggerRound(
            round=i, beta=b, episodes=len(own), transitions=transitions,
            success_rate=sum(e["outcome"] == "win" for e in own) / max(len(own), 1),
            learner_share=share, label_gap=gap, bc_loss_last=float(np.mean(losses[-50:]))))
    return out
