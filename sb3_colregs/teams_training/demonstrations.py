"""Demonstrations for team training: a heuristic of the learning team's own side drives it, its actions go into the
replay buffer, and :mod:`sb3_colregs.tesac.demonstrations` clones them (``train_team(..., demo_heuristic=...)``).

Action space. A heuristic's ``act(view, rng)`` gives each ship ``[rudder / δ_max, a₁]`` from
:func:`~sb3_colregs.teams.heuristics.steer`, with ``a₁ = 2 (U − U_min) / (U_max − U_min) − 1`` for a speed command
``U`` (clipped to [U_min, U_max]) and both clipped to [−1, 1]; the env maps an action back by
``δ = a₀ δ_max`` and ``U = U_min + (a₁ + 1) (U_max − U_min) / 2`` (``ColregsTeamEnv._command``), the exact inverse.
So a heuristic acts in the learner's own action space, ``Box(-1, 1, (2,))``, and its actions are stored as they
are (through SB3's ``policy.scale_action``, the identity on that box, as every training action is); a ship out of
play gets ``[0, −1]`` from the heuristic and ignores its action in the env, as it does the learner's.
``tests/test_team_demonstrations.py`` checks the round trip speed command → action → env command.

Layout. The buffer has one column per learning agent and env copy (column ``c · n_agents + j`` is agent ``j`` of
copy ``c``, as in :class:`~sb3_colregs.teams_training.vec_env.TeamVecEnv`). Episode ``i`` (reset seed
``seed + i``) runs in copy ``i % n_copies``; a copy's episode fills its ``n_agents`` columns with equal lengths
(all agents of a team env end together). A copy whose episodes end before the longest copy's goes on with its next
episodes (seeds ``seed + i`` for ``i >= n_episodes``), the last one cut where the longest ends and stored as a
time-limit truncation: the rule of :func:`~sb3_colregs.tesac.demonstrations.collect_demonstrations`, whose
:class:`~sb3_colregs.tesac.demonstrations.ColumnRollout` / ``EpisodeRecord`` columns these are, so
:func:`~sb3_colregs.tesac.demonstrations.store_demonstrations` writes them (replay buffer and ``demo_buffer``).
No noise is added: the stored action is the heuristic's own (executed = label). With a learner (DAgger,
:mod:`sb3_colregs.teams_training.dagger`) each agent's step executes the heuristic's action with probability β and
the learner's otherwise; the heuristic's action is the label either way.

Opponents. Each demonstration episode's opponent is a PFSP pick from the training pool (as in training), drawn by
a copy of the pool with its own generator, ``numpy.random.default_rng(seed)``: the training pool's generator and
its results are untouched (the heuristic's results are not the learner's). The heuristic of copy ``c`` draws from
``numpy.random.default_rng(seed + c)`` (only ``evasive`` draws at all), reset at every episode with
``heuristic.reset(view, rng)``.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from sb3_colregs.teams import HEURISTICS, make_heuristic
from sb3_colregs.tesac.demonstrations import (
    ColumnPlan,
    ColumnRollout,
    EpisodeRecord,
    column_noise_state,
    store_demonstrations,
)

__all__ = ["TEAM_DEMO_SEED_OFFSET", "TeamLearner", "check_demo_heuristic", "collect_team_demonstrations", "demo_source",
           "rollout_team_copy", "seed_team_replay_buffer"]

#: A policy of the whole learning team for DAgger: the observation of each agent → the action of each agent.
TeamLearner = Callable[[dict[str, dict[str, np.ndarray]]], dict[str, np.ndarray]]

#: Offset of the demonstrations' reset seeds from the run seed (as the single-ship recipe's ``DEMO_SEED_OFFSET``):
#: disjoint from the training seeds and from the evaluation seeds (1000 on).
TEAM_DEMO_SEED_OFFSET = 3_000_000


def check_demo_heuristic(name: Any, task: str, side: str, option: str = "demo_heuristic") -> None:
    """Raise a ``ValueError`` naming ``option`` unless ``name`` is a heuristic that plays ``side`` of ``task``.

    :param name: the heuristic's name.
    :param task: the task name (``env.task``).
    :param side: the learning team's side.
    :param option: the option's name in the message.
    """
    if not isinstance(name, str) or name not in HEURISTICS:
        raise ValueError(f"{option}: unknown heuristic {name!r}; known: {sorted(HEURISTICS)}")
    cls = HEURISTICS[name]
    if side not in cls.sides:
        raise ValueError(f"{option}: {name!r} plays the {'/'.join(cls.sides)} side, the learning team is {side} "
                         f"(a demonstrator must play the learning team's own side)")
    if task not in cls.tasks:
        raise ValueError(f"{option}: {name!r} plays the tasks {cls.tasks}, not {task!r}")


def rollout_team_copy(env: Any, heuristic: Any, plan: ColumnPlan, learner: TeamLearner | None = None
                      ) -> tuple[list[ColumnRollout], list[dict[str, Any]]]:
    """Roll out one copy's demonstrations: ``heuristic`` drives the learning team of ``env`` (module docstring).

    :param env: a team env (a :class:`~sb3_colregs.teams.pool_env.PoolOpponentEnv` draws each episode's opponent
        from its source), not reset by itself.
    :param heuristic: a team policy of the learning side (``act(view, rng)``, ``reset(view, rng)``).
    :param plan: first seed, seed stride, episodes and/or step limit; ``noise_state`` is the state of the generator
        of the heuristic and of the DAgger mixture (the noise fields are unused: no noise is added);
        ``expert_prob`` is DAgger's β with a learner.
    :param learner: None, or a policy of the whole learning team (observations per agent → actions per agent,
        :data:`TeamLearner`): each agent's action at each step is then the heuristic's with probability
        ``plan.expert_prob`` and the learner's otherwise, drawn per agent and step; the heuristic labels every
        step (:attr:`EpisodeRecord.labels`, :attr:`EpisodeRecord.learner_actions`; module
        :mod:`sb3_colregs.teams_training.dagger`).
    :return: one :class:`ColumnRollout` per learning agent (``env.possible_agents`` order) and, per episode,
        ``{"seed", "opponent", "outcome", "steps", "cut"}``.
    """
    plan.check(learner is not None)
    team = env.unwrapped
    agents = list(team.possible_agents)
    rng = np.random.default_rng()
    rng.bit_generator.state = plan.noise_state
    columns = [ColumnRollout() for _ in agents]
    log: list[dict[str, Any]] = []
    steps, j = 0, 0
    while (plan.n_episodes is None or j < plan.n_episodes) and (plan.max_steps is None or steps < plan.max_steps):
        seed = plan.first_seed + j * plan.stride
        obs, _ = env.reset(seed=seed)
        side = team.learning_team
        reset = getattr(heuristic, "reset", None)
        if callable(reset):
            reset(team.team_view(side, observations=False), rng)
        reset_obs = {a: {k: np.array(v, copy=True) for k, v in obs[a].items()} for a in agents}
        frames: dict[str, dict[str, list[np.ndarray]]] = {a: {k: [] for k in obs[a]} for a in agents}
        actions: dict[str, list[np.ndarray]] = {a: [] for a in agents}
        labels: dict[str, list[np.ndarray]] = {a: [] for a in agents}
        proposals: dict[str, list[np.ndarray]] = {a: [] for a in agents}
        rewards: dict[str, list[float]] = {a: [] for a in agents}
        terms: dict[str, list[bool]] = {a: [] for a in agents}
        truncs: dict[str, list[bool]] = {a: [] for a in agents}
        infos: dict[str, list[dict[str, Any]]] = {a: [] for a in agents}
        done = cut = False
        while not done:
            act = heuristic.act(team.team_view(side, observations=False), rng)
            label = {a: np.asarray(act[a], dtype=np.float32).reshape(2) for a in agents}
            step_actions = dict(label)
            if learner is not None:
                # Whether each agent follows the heuristic is drawn before the learner is asked: the draws (and
                # so the next episodes) do not depend on what the learner proposes.
                expert = {a: rng.random() < plan.expert_prob for a in agents}
                if not all(expert.values()):
                    proposed = learner(obs)
                for a in agents:
                    if expert[a]:
                        proposals[a].append(np.full(2, np.nan, dtype=np.float32))
                    else:
                        step_actions[a] = np.clip(np.asarray(proposed[a], dtype=np.float32).reshape(2), -1.0, 1.0)
                        proposals[a].append(step_actions[a])
            obs, rew, term, trunc, info = env.step(step_actions)
            steps += 1
            ended = any(term.values()) or any(trunc.values())
            cut = not ended and plan.max_steps is not None and steps >= plan.max_steps
            done = ended or cut
            for a in agents:
                for k in frames[a]:
                    frames[a][k].append(np.array(obs[a][k][-1], copy=True))
                t_a = bool(term[a])
                tr_a = bool(trunc[a] or cut)
                actions[a].append(step_actions[a])
                labels[a].append(label[a])
                rewards[a].append(float(rew[a]))
                terms[a].append(t_a)
                truncs[a].append(tr_a)
                infos[a].append(dict(info[a], **{"TimeLimit.truncated": tr_a and not t_a}))
        for col, a in zip(columns, agents):
            acts = np.stack(actions[a])
            col.episodes.append(EpisodeRecord(
                seed=seed, reset_obs=reset_obs[a], frames={k: np.stack(v) for k, v in frames[a].items()},
                actions=acts, rewards=np.asarray(rewards[a], dtype=np.float64), terminated=np.asarray(terms[a]),
                truncated=np.asarray(truncs[a]), infos=infos[a], cut=cut, labels=np.stack(labels[a]),
                learner_actions=np.stack(proposals[a]) if learner is not None else None))
        last = infos[agents[0]][-1]
        log.append({"seed": seed, "opponent": getattr(env, "opponent_name", None),
                    "outcome": None if cut else last.get("outcome"), "steps": len(actions[agents[0]]), "cut": cut})
        j += 1
    for col in columns:
        col.noise_state = rng.bit_generator.state
    return columns, log


def collect_team_demonstrations(envs: Sequence[Any], heuristic: str | Callable[[], Any], n_episodes: int, seed: int,
                                learner: TeamLearner | None = None, expert_prob: float = 1.0
                                ) -> tuple[list[ColumnRollout], list[dict[str, Any]]]:
    """The buffer columns of ``n_episodes`` demonstration episodes over the copies ``envs`` (module docstring).

    :param envs: one team env per copy (separate from the training envs).
    :param heuristic: the heuristic's name, or a factory of team policies (one per copy).
    :param n_episodes: complete episodes (>= 1); episode ``i`` is reset with ``seed + i``.
    :param seed: seed of the first episode and of the heuristics' generators.
    :param learner: with DAgger, the learning team's policy (:func:`rollout_team_copy`).
    :param expert_prob: DAgger's β (1 without a learner).
    :return: the columns in buffer order (copy-major) and the per-episode log of :func:`rollout_team_copy`
        (with ``"copy"``; the filling episodes have ``"fill": True``).
    """
    if isinstance(n_episodes, bool) or not isinstance(n_episodes, int) or n_episodes < 1:
        raise ValueError(f"n_episodes: must be an int >= 1, got {n_episodes!r}")
    factory = (lambda: make_heuristic(heuristic)) if isinstance(heuristic, str) else heuristic
    n = len(envs)
    policies = [factory() for _ in range(n)]
    counts = [len(range(c, n_episodes, n)) for c in range(n)]
    per_copy, log = [], []
    for c in range(n):
        plan = ColumnPlan(seed + c, n, counts[c], None, column_noise_state(seed, c), 0.0, 0.0, expert_prob)
        cols, episodes = rollout_team_copy(envs[c], policies[c], plan, learner) if counts[c] else ([], [])
        per_copy.append(cols)
        log += [dict(e, copy=c, fill=False) for e in episodes]
    rows = max(cols[0].n_steps for cols in per_copy if cols)
    for c, cols in enumerate(per_copy):
        have = cols[0].n_steps if cols else 0
        if have < rows:
            state = cols[0].noise_state if cols else column_noise_state(seed, c)
            plan = ColumnPlan(seed + c + n * counts[c], n, None, rows - have, state, 0.0, 0.0, expert_prob)
            extra, episodes = rollout_team_copy(envs[c], policies[c], plan, learner)
            if not cols:
                per_copy[c] = cols = [ColumnRollout() for _ in extra]
            for col, more in zip(cols, extra):
                col.episodes.extend(more.episodes)
                col.noise_state = more.noise_state
            log += [dict(e, copy=c, fill=True) for e in episodes]
    return [col for cols in per_copy for col in cols], log


def seed_team_replay_buffer(model: Any, envs: Sequence[Any], heuristic: str, n_episodes: int, seed: int
                            ) -> dict[str, Any]:
    """Add ``n_episodes`` episodes of ``heuristic`` driving the learning team to ``model.replay_buffer`` and to a
    new ``model.demo_buffer`` (module docstring).

    :param model: a TE-SAC (or SB3 off-policy) model of a :class:`TeamVecEnv` with ``len(envs)`` copies.
    :param envs: one team env per copy, separate from the training envs (their opponents from a source).
    :param heuristic: a heuristic of the learning team's side.
    :param n_episodes: complete episodes (>= 1).
    :param seed: reset seed of the first episode (episode ``i``: ``seed + i``), seed of the generators.
    :return: ``{"heuristic", "episodes", "transitions", "extra_transitions", "win_rate", "opponents",
        "episode_log"}``: ``transitions`` over all columns, ``extra_transitions`` of them from the filling
        episodes, ``win_rate`` the heuristic's over the ``n_episodes`` episodes, ``opponents`` their count per
        opponent.
    """
    team = envs[0].unwrapped
    check_demo_heuristic(heuristic, team.task, team.learning_team)
    columns, log = collect_team_demonstrations(envs, heuristic, n_episodes, seed)
    store_demonstrations(model, columns, seed)
    own = [e for e in log if not e["fill"]]
    rows = columns[0].n_steps
    opponents: dict[str, int] = {}
    for e in own:
        opponents[str(e["opponent"])] = opponents.get(str(e["opponent"]), 0) + 1
    return {"heuristic": heuristic, "episodes": n_episodes, "transitions": rows * len(columns),
            "extra_transitions": rows * len(columns) - sum(e["steps"] for e in own) * len(team.possible_agents),
            "win_rate": sum(e["outcome"] == "win" for e in own) / n_episodes, "opponents": opponents,
            "episode_log": log}


def demo_source(pool: Any, seed: int) -> Any:
    """The opponent source of the demonstrations: a copy of ``pool`` (its members and win rates) picking with its
    own generator ``default_rng(seed)``, as an :class:`AdversaryPoolCallback` that saves nothing (module
    docstring)."""
    from sb3_colregs.teams_training.pool_callback import AdversaryPoolCallback

    mirror = copy.deepcopy(pool)
    mirror.rng = np.random.default_rng(seed)
    return AdversaryPoolCallback(mirror, save_pool=False)
