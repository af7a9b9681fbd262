"""Running team policies against named opponents on seeded episodes (the team side of the evaluation harness).

A :class:`TeamJob` is one (learner, opponent) pair: the learning team driven by a team policy (a model zip through
:class:`~sb3_colregs.teams_training.snapshot.SnapshotPolicy`, a heuristic of the learning side, or the random
baseline), the other team by the opponent inside the env. :func:`run_team_evaluation` plays every job on the same
seeded episodes and writes each finished (or crashed) episode at once as one JSON line, as the single-ship loop of
:mod:`~sb3_colregs.evaluation.runner` does, so a crash or an interrupt never loses the episodes already run.

Seeding: episode ``e`` of seed ``s`` resets the env with :func:`~sb3_colregs.evaluation.runner.episode_seed`
``(s, e)`` (the same layouts as the single-ship path's episodes of that seed would get, and the same for every
learner and opponent); the learner gets ``numpy.random.default_rng(reset_seed)`` as its generator. Each job builds
a fresh learner (``make_learner()``), so a job's episodes do not depend on which other jobs ran before it.
"""

from __future__ import annotations

import json
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sb3_colregs.evaluation.runner import episode_seed, jsonable
from sb3_colregs.teams_training.evaluation import play_team_episode

__all__ = ["TeamEvaluationRun", "TeamJob", "run_team_episode", "run_team_evaluation", "team_episode_record"]


@dataclass
class TeamJob:
    """One learner against one opponent.

    :param learner: label of the learning team's policy in the tables.
    :param opponent: label of the opponent.
    :param make_learner: builds the learner (a team policy: ``act(view, rng)``, optional ``reset``) for this job.
    :param make_env: builds the team env with this job's opponent set.
    """

    learner: str
    opponent: str
    make_learner: Callable[[], Any]
    make_env: Callable[[], Any]


class _Timed:
    """A team policy that times its wrapped policy's ``act`` calls (decision time, as the single-ship records)."""

    def __init__(self, policy: Any) -> None:
        self.policy = policy
        self.times: list[float] = []

    def reset(self, view: Any, rng: np.random.Generator) -> None:
        reset = getattr(self.policy, "reset", None)
        if callable(reset):
            reset(view, rng)

    def act(self, view: Any, rng: np.random.Generator) -> dict[str, np.ndarray]:
        t0 = time.perf_counter()
        out = self.policy.act(view, rng)
        self.times.append(time.perf_counter() - t0)
        return out


def team_episode_record(metrics: dict[str, Any]) -> dict[str, Any]:
    """The flat episode record of one team episode's ``episode_metrics`` (the learning team's point of view).

    Collisions are counted in ships of the learning team: ``collisions`` in any collision, ``neutral_collisions``
    with a neutral vessel (*team–neutral*), ``team_collisions`` with a vessel that is not a neutral — a teammate,
    an opponent or the escorted ship (*team–team*; a ship may hit both kinds in one step).

    :param metrics: ``info[agent]["episode_metrics"]`` (:class:`~sb3_colregs.teams.metrics.TeamEpisodeMetrics`).
    :return: the record's outcome, collision, compliance, energy and length fields, and ``per_ship``.
    """
    per_ship = list(metrics.get("per_ship") or [])
    return {
        "task": metrics["task"],
        "learning_team": metrics["learning_team"],
        "outcome": metrics["outcome"],
        "reason": metrics["reason"],
        "win": bool(metrics["win"]),
        "loss": bool(metrics["loss"]),
        "draw": bool(metrics["draw"]),
        "duration_s": float(metrics["duration_s"]),
        "n_team": int(metrics["n_team"]),
        "team_lost": int(metrics["team_lost"]),
        "opponents_out": int(metrics["opponents_out"]),
        "collisions": int(metrics["collisions"]),
        "team_collisions": sum(int(s["collisions"]) > int(s["neutral_collisions"]) for s in per_ship),
        "neutral_collisions": int(metrics["neutral_collisions"]),
        "opponent_neutral_collisions": int(metrics["opponent_neutral_collisions"]),
        "groundings": int(metrics["groundings"]),
        "n_encounters": int(metrics["n_encounters"]),
        "n_compliant": int(metrics["n_compliant"]),
        "compliance_rate": metrics.get("compliance_rate"),
        "compliance_score": metrics.get("compliance_score"),
        "energy_mj": float(metrics["energy_mj"]),
        "episode_return": float(metrics["episode_return"]),
        "per_ship": jsonable(per_ship),
    }


def run_team_episode(env: Any, learner: Any, reset_seed: int, max_steps: int = 100_000) -> dict[str, Any]:
    """Play one episode and return its record (:func:`team_episode_record` plus steps and decision times).

    :param env: a :class:`~sb3_colregs.teams.env.ColregsTeamEnv` with its opponent set.
    :param learner: the learning team's policy.
    :param reset_seed: the env reset seed; the learner's generator is ``default_rng(reset_seed)``.
    :param max_steps: per-episode step guard.
    :return: the record; the env still holds the finished episode (for its picture).
    """
    timed = _Timed(learner)
    start = time.perf_counter()
    metrics = play_team_episode(env, timed, reset_seed, np.random.default_rng(int(reset_seed)), max_steps)
    ms = 1e3 * np.asarray(timed.times)
    return {**team_episode_record(metrics), "steps": len(timed.times),
            "decision_ms_mean": float(ms.mean()) if ms.size else None,
            "decision_ms_p95": float(np.percentile(ms, 95)) if ms.size else None,
            "wall_s": time.perf_counter() - start}


@dataclass
class TeamEvaluationRun:
    """What :func:`run_team_evaluation` produced.

    :param records: every episode record (crashed ones with ``status == "error"``), in run order.
    :param interrupted: the loop was stopped by KeyboardInterrupt.
    """

    records: list[dict[str, Any]] = field(default_factory=list)
    interrupted: bool = False

    @property
    def failures(self) -> list[dict[str, Any]]:
        """The crashed episodes."""
        return [r for r in self.records if r.get("status") == "error"]


def run_team_evaluation(
    jobs: Sequence[TeamJob],
    seeds: Sequence[int],
    episodes: int,
    jsonl_path: str | Path | None = None,
    max_steps: int = 100_000,
    on_episode: Callable[[dict[str, Any]], None] | None = None,
    on_finished: Callable[[dict[str, Any], Any], None] | None = None,
) -> TeamEvaluationRun:
    """Play every job on the same seeded episodes (module docstring).

    :param jobs: the (learner, opponent) pairs.
    :param seeds: evaluation seeds (>= 0).
    :param episodes: episodes per seed, >= 1.
    :param jsonl_path: append one JSON line per episode here (flushed at once).
    :param max_steps: per-episode step guard.
    :param on_episode: called with each record (progress reporting).
    :param on_finished: called with ``(record, env)`` of each finished episode right after its record is written,
        while the env still holds the episode (to picture it); it should not raise.
    :return: the :class:`TeamEvaluationRun`.
    """
    run = TeamEvaluationRun()
    out = open(jsonl_path, "a", encoding="utf-8") if jsonl_path is not None else None
    try:
        for job in jobs:
            env: Any = None
            learner: Any = None
            setup_error: str | None = None
            try:
                env, learner = job.make_env(), job.make_learner()
            except Exception as exc:  # every episode of the job is then reported with the cause
                setup_error = f"{type(exc).__name__}: {exc}"
            try:
                for seed in seeds:
                    for e in range(episodes):
                        reset_seed = episode_seed(seed, e)
                        head = {"learner": job.learner, "opponent": job.opponent, "seed": int(seed), "episode": e,
                                "reset_seed": reset_seed}
                        finished = False
                        if setup_error is not None:
                            record = {**head, "status": "error", "error": setup_error}
                        else:
                            try:
                                record = {**head, "status": "ok", **run_team_episode(env, learner, reset_seed,
                                                                                     max_steps)}
                                finished = True
                            except Exception as exc:  # a crash must not lose the other episodes
                                record = {**head, "status": "error", "error": f"{type(exc).__name__}: {exc}",
                                          "traceback": traceback.format_exc()}
                        run.records.append(record)
                        if out is not None:
                            out.write(json.dumps(jsonable(record)) + "\n")
                            out.flush()
                        if on_finished is not None and finished:
                            on_finished(record, env)
                        if on_episode is not None:
                            on_episode(record)
            finally:
                if env is not None:
                    env.close()
    except KeyboardInterrupt:
        run.interrupted = True
    finally:
        if out is not None:
            out.close()
    return run
