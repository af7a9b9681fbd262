"""Evaluate a team policy against named opponents: win / loss / draw with 95 % Wilson intervals.

:func:`evaluate_team` plays ``n_episodes`` seeded episodes per opponent (episode i of every opponent and every
learner has the reset seed ``seed + i``, so the layouts are the same for all of them) with the learning team
driven by a *team policy* (the interface of :mod:`sb3_colregs.teams.view`): a learned model
(:class:`~sb3_colregs.teams_training.snapshot.SnapshotPolicy`), a heuristic of the learning side, or
:class:`RandomTeamPolicy`, the baseline of uniform random actions. Per opponent it returns the outcome rates of
:func:`~sb3_colregs.teams.metrics.outcome_rates` plus the means of the team metrics (collisions, neutral
collisions, COLREGs compliance towards neutrals pooled over the episodes, energy, return).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sb3_colregs.envs.metrics import pooled_compliance_rate
from sb3_colregs.teams import make_heuristic, make_team_env
from sb3_colregs.teams.metrics import outcome_rates
from sb3_colregs.teams.view import TeamView

__all__ = ["RandomTeamPolicy", "evaluate_team", "learner_policy", "play_team_episode", "strategy_degradation"]


class RandomTeamPolicy:
    """Uniform random actions in [−1, 1]² for every ship (the random baseline), from its own generator.

    :param seed: seed of its generator (reset at every episode start from ``seed`` and the episode count, so that
        an evaluation repeats).
    """

    def __init__(self, seed: int = 0) -> None:
        self.seed = seed
        self._episode = 0
        self._rng = np.random.default_rng(seed)

    def reset(self, view: TeamView, rng: np.random.Generator) -> None:
        self._rng = np.random.default_rng((self.seed, self._episode))
        self._episode += 1

    def act(self, view: TeamView, rng: np.random.Generator) -> dict[str, np.ndarray]:
        return {a: self._rng.uniform(-1.0, 1.0, 2) for a in view.agents}


def learner_policy(spec: str, seed: int = 0) -> Any:
    """A learning-side team policy from a spec: ``"random"``, a heuristic name, or a path to a model zip."""
    if spec == "random":
        return RandomTeamPolicy(seed)
    if spec.endswith(".zip"):
        from sb3_colregs.teams_training.snapshot import SnapshotPolicy

        return SnapshotPolicy.load(spec)
    return make_heuristic(spec)


def play_team_episode(env: Any, learner: Any, reset_seed: int, rng: np.random.Generator,
                      max_steps: int = 100_000) -> dict[str, Any]:
    """Play one episode of ``env`` with ``learner`` driving the learning team, to its end.

    :param env: a :class:`~sb3_colregs.teams.env.ColregsTeamEnv` (its opponent already set).
    :param learner: a team policy of the learning side (``act(view, rng)``, optional ``reset``).
    :param reset_seed: the env's reset seed (the layout, the neutrals, the opponent's randomness).
    :param rng: the generator handed to the learner.
    :param max_steps: guard against an episode that never ends (RuntimeError).
    :return: ``info["episode_metrics"]`` of the last step (:class:`~sb3_colregs.teams.metrics.TeamEpisodeMetrics`
        as a dict); the env still holds the finished episode (its world, layout and statuses), e.g. to picture it.
    """
    env.reset(seed=int(reset_seed))
    side = env.learning_team
    if callable(getattr(learner, "reset", None)):
        learner.reset(env.team_view(side), rng)
    info: dict[str, Any] = {}
    for _ in range(max_steps):
        if not env.agents:
            break
        _, _, _, _, infos = env.step(learner.act(env.team_view(side), rng))
        info = next(iter(infos.values()))
    if env.agents or "episode_metrics" not in info:
        raise RuntimeError(f"the team episode did not end within max_steps = {max_steps}")
    return info["episode_metrics"]


def evaluate_team(learner: Any, task: str, opponents: Sequence[str], n_episodes: int, seed: int = 0,
                  **env_kwargs: Any) -> dict[str, dict[str, Any]]:
    """Outcome rates and team metrics of ``learner`` against each opponent (module docstring).

    :param learner: a team policy of the learning side (``act(view, rng)``, optional ``reset``).
    :param task: a team task or registered id.
    :param opponents: heuristic names, model zips (played through ``SnapshotPolicy``) or team policies of the other
        side.
    :param n_episodes: episodes per opponent, >= 1.
    :param seed: reset seed of episode 0.
    :param env_kwargs: further :func:`~sb3_colregs.teams.make_team_env` options.
    :return: per opponent name: ``outcome_rates`` keys (``n``, ``win``, ``loss``, ``draw``), ``outcomes`` (per
        episode, in seed order), ``reasons`` (count per end reason), ``collision_episodes`` (episodes with a
        learning-team collision), ``n_encounters`` and ``n_compliant`` (COLREGs encounters with neutrals, summed
        over the team and the episodes) and ``means`` (collisions, neutral collisions, energy, return per
        episode; compliance pooled).
    :raises ValueError: for a bad ``n_episodes`` or a learner without ``act``.
    """
    if isinstance(n_episodes, bool) or not isinstance(n_episodes, int) or n_episodes < 1:
        raise ValueError(f"n_episodes: must be an int >= 1, got {n_episodes!r}")
    if not callable(getattr(learner, "act", None)):
        raise ValueError(f"learner: must have act(view, rng), got {learner!r}")
    results: dict[str, dict[str, Any]] = {}
    for opponent in opponents:
        name = opponent if isinstance(opponent, str) else type(opponent).__name__
        if isinstance(opponent, str) and opponent.endswith(".zip"):  # a snapshot / nemesis zip
            from sb3_colregs.teams_training.snapshot import SnapshotPolicy

            name, opponent = Path(opponent).stem, SnapshotPolicy.load(opponent)
        env = make_team_env(task, opponent=opponent, **env_kwargs)
        episodes = [play_team_episode(env, learner, seed + i, np.random.default_rng((seed, i)))
                    for i in range(n_episodes)]
        res = outcome_rates(episodes)
        reasons: dict[str, int] = {}
        for ep in episodes:
            reasons[ep["reason"]] = reasons.get(ep["reason"], 0) + 1
        compliance = pooled_compliance_rate(episodes)
        res["reasons"] = reasons
        res["outcomes"] = [ep["outcome"] for ep in episodes]
        res["collision_episodes"] = sum(ep["collisions"] > 0 for ep in episodes)
        res["n_encounters"] = sum(ep["n_encounters"] for ep in episodes)
        res["n_compliant"] = sum(ep["n_compliant"] for ep in episodes)
        res["means"] = {
            "collisions": float(np.mean([ep["collisions"] for ep in episodes])),
            "neutral_collisions": float(np.mean([ep["neutral_collisions"] for ep in episodes])),
            "energy_mj": float(np.mean([ep["energy_mj"] for ep in episodes])),
            "episode_return": float(np.mean([ep["episode_return"] for ep in episodes])),
            "duration_s": float(np.mean([ep["duration_s"] for ep in episodes])),
            "compliance_rate": compliance,
        }
        results[name] = res
    return results


def strategy_degradation(results: dict[str, dict[str, Any]], seen: Sequence[str], unseen: Sequence[str]
                         ) -> dict[str, float]:
    """The drop of the win rate against opponents not met in training (the paper's strategy degradation rate).

    Win rates are pooled over the episodes of each group (wins / episodes): ``drop = seen − unseen`` (points of
    win rate) and ``relative = drop / seen`` (NaN when the seen win rate is 0).

    :param results: an :func:`evaluate_team` result.
    :param seen: the opponents of the training pool.
    :param unseen: held-out opponents.
    :raises ValueError: for an empty group or a name missing from ``results``.
    """
    rates = {}
    for label, names in (("seen", seen), ("unseen", unseen)):
        missing = [n for n in names if n not in results]
        if not names or missing:
            raise ValueError(f"{label}: must name opponents of the results, missing {missing or 'all'}")
        rates[label] = sum(results[n]["win"]["k"] for n in names) / sum(results[n]["n"] for n in names)
    drop = rates["seen"] - rates["unseen"]
    return {"seen_win_rate": rates["seen"], "unseen_win_rate": rates["unseen"], "drop": drop,
            "relative": drop / rates["seen"] if rates["seen"] > 0 else float("nan")}
