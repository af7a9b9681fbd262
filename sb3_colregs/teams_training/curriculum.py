"""Curriculum phases 3 and 4 of the paper (Table 4) for a team run: 2 v 2, then the full N v M.

The single-ship curriculum (``sb3_colregs.tesac.callbacks.PAPER_PHASES``: static → dynamic → encounters) trains
a policy on the single-ship observation; the team env's observation has two more keys (``kind``, ``task``), so a
team run is a run of its own and starts with :data:`team_phases`:

- ``phase2_traffic`` — the team-equivalent of Table 4's phase 2: the learning team at 2 v 2 among the neutral
  traffic against opponents that hold their course (``hold_course``), until the collision rate (episodes in which
  a learning-team ship collided) is below 2 %;
- ``phase3_2v2`` — Table 4's phase 3: 2 v 2 against the adversary pool, until the win rate exceeds 80 %;
- ``phase4_full`` — Table 4's phase 4: the task's full sizes (``DEFAULT_SIZES``, the paper's) against the pool;
  the last phase (its criterion is evaluated and logged, and advances nowhere).

:class:`TeamCurriculumCallback` is a :class:`~sb3_colregs.tesac.callbacks.CurriculumCallback` whose evaluation is
:func:`~sb3_colregs.teams_training.evaluation.evaluate_team` of the learner (deterministic) against the phase's
evaluation opponents, pooled: ``win_rate``, ``loss_rate``, ``draw_rate``, ``collision_rate``, ``compliance_rate``
(towards neutrals) and ``mean_reward``. A phase's ``scenario`` is the task and its ``scenario_kwargs`` hold
``sizes`` (the size keywords of :func:`~sb3_colregs.teams.make_team_env`) and ``opponents`` (heuristic names the
phase trains and evaluates against; None: the pool). The number of agents, hence of VecEnv columns and of replay
columns, changes between phases, which an SB3 model cannot do inside ``learn``: on advancing the callback stops
``learn``, and :func:`~sb3_colregs.teams_training.recipe.train_team_curriculum` rebuilds the env for the new phase,
gives the model a fresh replay buffer with the new number of columns (the windows of the old episodes cannot be
continued) and calls ``learn`` again with the step count kept.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sb3_colregs.teams import DEFAULT_SIZES, SIZE_KEYWORDS
from sb3_colregs.teams.tasks import check_task
from sb3_colregs.teams_training.evaluation import evaluate_team
from sb3_colregs.teams_training.snapshot import SnapshotPolicy
from sb3_colregs.tesac.callbacks import CurriculumCallback, CurriculumPhase

__all__ = ["TeamCurriculumCallback", "phase_sizes", "team_phases"]


def team_phases(task: str = "area_defense", win_rate: float = 0.8, collision_rate: float = 0.02
                ) -> tuple[CurriculumPhase, ...]:
    """The team curriculum of ``task`` (module docstring): phase 2 (traffic), 3 (2 v 2), 4 (full sizes).

    :param task: ``"escort"``, ``"area_defense"`` or ``"pursuit_evasion"``.
    :param win_rate: phase 3's criterion, win rate > this (paper: 80 %).
    :param collision_rate: phase 2's criterion, collision rate < this (paper's phase 2: 2 %).
    """
    task = check_task(task)
    keys = SIZE_KEYWORDS[task]
    small = {keys["blue"]: 2, keys["red"]: 2}
    full = {keys["blue"]: DEFAULT_SIZES[task][0], keys["red"]: DEFAULT_SIZES[task][1]}
    return (
        CurriculumPhase("phase2_traffic", task, "collision_rate", "<", collision_rate,
                        {"sizes": small, "opponents": ["hold_course"]}),
        CurriculumPhase("phase3_2v2", task, "win_rate", ">", win_rate, {"sizes": small, "opponents": None}),
        CurriculumPhase("phase4_full", task, "win_rate", ">", win_rate, {"sizes": full, "opponents": None}),
    )


def phase_sizes(phase: CurriculumPhase) -> dict[str, int]:
    """The team sizes (``make_team_env`` keywords) of a team phase."""
    return dict(phase.scenario_kwargs.get("sizes") or {})


class TeamCurriculumCallback(CurriculumCallback):
    """The curriculum on team envs: win-rate criteria, a new env per phase (module docstring).

    :param phases: team phases (default :func:`team_phases` of area defense).
    :param eval_opponents: evaluation opponents of the phases that train against the pool (heuristic names).
    :param eval_freq: evaluate every this many callback calls (vector steps).
    :param n_eval_episodes: episodes per evaluation opponent.
    :param eval_seed: reset seed of the first evaluation episode (apart from the training seeds).
    :param env_kwargs: further :func:`~sb3_colregs.teams.make_team_env` options of the evaluation envs.
    :param log_path: optional folder for ``curriculum.jsonl``.
    :param verbose: 1 prints each evaluation and switch.
    """

    def __init__(self, phases: Sequence[CurriculumPhase] | None = None,
                 eval_opponents: Sequence[str] = ("direct_rush", "split_rush", "evasive"), eval_freq: int = 5000,
                 n_eval_episodes: int = 5, eval_seed: int = 10_000, env_kwargs: dict[str, Any] | None = None,
                 log_path: str | Path | None = None, verbose: int = 1) -> None:
        super().__init__(None, team_phases() if phases is None else phases, eval_freq,  # type: ignore[arg-type]
                         n_eval_episodes, log_path, True, verbose)
        if not eval_opponents:
            raise ValueError("eval_opponents: must name at least one heuristic")
        self.eval_opponents = tuple(eval_opponents)
        self.eval_seed = int(eval_seed)
        self.env_kwargs = dict(env_kwargs or {})
        #: Index of the phase the training env was built for; the recipe sets it after building.
        self.built_index = self.phase_index
        self._evaluations = 0

    @property
    def pending(self) -> bool:
        """The curriculum has advanced past the phase the training env was built for."""
        return self.phase_index != self.built_index

    def opponents(self, phase: CurriculumPhase | None = None) -> tuple[str, ...] | None:
        """The fixed opponents of a phase (None: the pool's)."""
        fixed = (phase or self.phase).scenario_kwargs.get("opponents")
        return None if fixed is None else tuple(fixed)

    def _switch(self, index: int) -> None:
        # The env of the new phase has other agents: the recipe builds it once learn has stopped (_on_step).
        self.phase_index = index

    def evaluate(self) -> dict[str, float]:
        """The learner against the phase's evaluation opponents, pooled (module docstring)."""
        phase = self.phase
        opponents = self.opponents(phase) or self.eval_opponents
        # Each evaluation has its own seeds, so a phase is not judged on one fixed set of layouts.
        seed = self.eval_seed + 1000 * self._evaluations
        self._evaluations += 1
        res = evaluate_team(SnapshotPolicy(self.model, self.deterministic), phase.scenario, opponents,
                            self.n_eval_episodes, seed, **{**self.env_kwargs, **phase_sizes(phase)})
        n = sum(r["n"] for r in res.values())
        out = {f"{o}_rate": sum(r[o]["k"] for r in res.values()) / n for o in ("win", "loss", "draw")}
        out["collision_rate"] = sum(r["collision_episodes"] for r in res.values()) / n
        encounters = sum(r["n_encounters"] for r in res.values())
        out["compliance_rate"] = (sum(r["n_compliant"] for r in res.values()) / encounters if encounters
                                  else float("nan"))
        out["mean_reward"] = float(np.mean([r["means"]["episode_return"] for r in res.values()]))
        return out

    def _on_step(self) -> bool:
        super()._on_step()
        return not self.pending
