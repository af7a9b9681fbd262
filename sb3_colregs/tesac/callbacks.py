"""Training callbacks: the paper's curriculum (Chen et al. 2025, Table 4) driven by evaluation results.

Phases (Table 4), each advancing automatically when its criterion holds on an evaluation run:

1. ``static``  — islands only, until the success rate exceeds 98 %;
2. ``dynamic`` — neutral vessels on straight tracks, until the collision rate is below 2 %;
3. ``encounters`` — not in the paper's Table 4 (which goes from neutral traffic to the adversarial phases): random
   single- and multi-ship encounters in open water (:func:`~sb3_colregs.scenarios.generators.random_encounter`:
   every target on a near-collision course, half of them COLREGs-following give-way ships, half keeping course),
   until the success rate exceeds 98 % *and* the pooled COLREGs compliance rate reaches 95 % — the two targets
   of the project's evaluation. On the random-traffic stage the scored encounters are too few to learn or judge
   the rules from (docs/results.md, "Curriculum stage 2"), hence a stage where every episode has them. The test
   suites stay out of training: the 22 Imazu cases are fixed geometries of their own generator and
   ``ColregsCrossing-v0`` episodes come from the crossing generator, neither of which the curriculum uses;
4. and later: the adversarial phases of Table 4 — 2 v 2 until the win rate exceeds 80 %, then the full N v M —
   run on the team env, whose observation (graph window plus ``kind`` and ``task`` keys) differs from the
   single-ship one, so a team run is a run of its own: ``sb3_colregs.teams_training.curriculum`` (layer 9) has
   its phases (``TEAM_PHASES``) and a :class:`CurriculumCallback` subclass that evaluates the ``win_rate`` metrics
   and rebuilds the team env with the next phase's sizes. Meta-learning is not part of this release.

A phase's criterion is one comparison (``metric op threshold``) plus any number of further ones (``also``), all of
which must hold.

Advancing calls ``env_method("set_scenario", name)`` on the training and the evaluation VecEnvs, so it works
with ``DummyVecEnv`` and ``SubprocVecEnv`` alike; every evaluation and every switch is logged
(``curriculum/*`` keys in the SB3 logger, and a line on stdout with ``verbose >= 1``).

A resumed run continues the curriculum: :meth:`CurriculumCallback.state_dict` (current phase, evaluation history)
goes into the resume bundle and :meth:`CurriculumCallback.load_state_dict` puts it back before training starts;
the new run folder's ``curriculum.jsonl`` then starts with the history it inherited.
"""

from __future__ import annotations

import json
import math
import operator
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecEnv

from sb3_colregs.envs.metrics import pooled_compliance_rate

_OPS: dict[str, Callable[[float, float], bool]] = {
    ">": operator.gt,
    "<": operator.lt,
    ">=": operator.ge,
    "<=": operator.le,
}
#: Criterion metrics: the single-ship evaluation's (:func:`evaluate_episodes`) and the team tasks' outcome rates
#: (``win_rate``, ``loss_rate``, ``draw_rate``; ``sb3_colregs.teams_training.curriculum`` evaluates those).
METRICS = ("success_rate", "collision_rate", "grounding_rate", "timeout_rate", "compliance_rate", "mean_reward",
           "win_rate", "loss_rate", "draw_rate")


@dataclass(frozen=True)
class CurriculumPhase:
    """One curriculum phase.

    :param name: label used in logs.
    :param scenario: scenario generator passed to the envs' ``set_scenario`` (e.g. ``"static"``).
    :param metric: evaluation metric of the criterion, one of :data:`METRICS`.
    :param op: comparison, one of ``>``, ``<``, ``>=``, ``<=``.
    :param threshold: the criterion's threshold (rates in [0, 1]).
    :param scenario_kwargs: options for the scenario generator (e.g. shorter routes).
    :param also: further ``(metric, op, threshold)`` comparisons that must hold as well.
    """

    name: str
    scenario: str
    metric: str
    op: str
    threshold: float
    scenario_kwargs: dict[str, Any] = field(default_factory=dict)
    also: tuple[tuple[str, str, float], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "also", tuple(tuple(c) for c in self.also))
        for i, criterion in enumerate(self.criteria):
            where = "" if i == 0 else f" (also[{i - 1}])"
            if len(criterion) != 3:
                raise ValueError(f"CurriculumPhase.also[{i - 1}] must be (metric, op, threshold), got {criterion!r}")
            metric, op, threshold = criterion
            if metric not in METRICS:
                raise ValueError(f"CurriculumPhase.metric{where} must be one of {METRICS}, got {metric!r}")
            if op not in _OPS:
                raise ValueError(f"CurriculumPhase.op{where} must be one of {sorted(_OPS)}, got {op!r}")
            if not (isinstance(threshold, (int, float)) and math.isfinite(threshold)):
                raise ValueError(f"CurriculumPhase.threshold{where} must be finite, got {threshold!r}")

    @property
    def criteria(self) -> tuple[tuple[str, str, float], ...]:
        """All comparisons of the criterion, the main one first."""
        return ((self.metric, self.op, self.threshold), *self.also)

    def met(self, results: dict[str, float]) -> bool:
        """Whether every comparison of the phase's criterion holds for an evaluation result (NaN never does)."""
        for metric, op, threshold in self.criteria:
            value = results.get(metric)
            if value is None or math.isnan(value) or not _OPS[op](value, threshold):
                return False
        return True


#: The encounter stage's scenarios: 1–3 targets on near-collision courses, half of them give-way ships, on
#: 3–4 km routes (~10 min of sailing at 5 m/s, so that an evaluation of 10 episodes stays short).
ENCOUNTER_SCENARIO: dict[str, Any] = {"max_targets": 3, "route_length": (3000.0, 4000.0), "colregs_fraction": 0.5}

#: Table 4 of the paper, phases 1–2, then the encounter stage (module docstring).
PAPER_PHASES: tuple[CurriculumPhase, ...] = (
    CurriculumPhase("phase1_static", "static", "success_rate", ">", 0.98),
    CurriculumPhase("phase2_dynamic", "dynamic", "collision_rate", "<", 0.02),
    CurriculumPhase("phase3_encounters", "random", "success_rate", ">", 0.98, dict(ENCOUNTER_SCENARIO),
                    also=(("compliance_rate", ">=", 0.95),)),
)


def evaluate_episodes(
    model: Any, env: VecEnv, n_episodes: int, deterministic: bool = True
) -> tuple[dict[str, float], list[dict[str, Any]]]:
    """Run ``n_episodes`` and aggregate the envs' ``info["episode_metrics"]``.

    :param model: anything with SB3's ``predict``.
    :param env: evaluation VecEnv of ColregsNav envs.
    :param n_episodes: number of episodes.
    :param deterministic: deterministic actions.
    :return: ``(aggregates, per-episode metrics)``; rates in [0, 1]. ``compliance_rate`` is the project's one
        definition, :func:`~sb3_colregs.envs.metrics.pooled_compliance_rate` (compliant encounters / encounters,
        pooled over the episodes), NaN when no episode had an encounter (so that a criterion on it never holds).
    """
    episodes: list[dict[str, Any]] = []

    def grab(local: dict[str, Any], _: dict[str, Any]) -> None:
        if local["done"]:
            info = local["info"]
            if "episode_metrics" not in info:
                raise RuntimeError("evaluation env did not report info['episode_metrics'] at episode end")
            episodes.append(info["episode_metrics"])

    rewards, _ = evaluate_policy(model, env, n_eval_episodes=n_episodes, deterministic=deterministic,
                                 callback=grab, return_episode_rewards=True, warn=False)
    rates = {
        f"{key}_rate": float(np.mean([bool(ep[key]) for ep in episodes]))
        for key in ("success", "collision", "grounding", "timeout")
    }
    compliance = pooled_compliance_rate(episodes)
    rates["compliance_rate"] = float("nan") if compliance is None else float(compliance)
    rates["mean_reward"] = float(np.mean(rewards))
    return rates, episodes


class CurriculumCallback(BaseCallback):
    """Evaluate every ``eval_freq`` steps and advance through ``phases`` when a criterion holds.

    :param eval_env: VecEnv used for evaluation (seeded apart from the training envs).
    :param phases: the curriculum, in order; the training envs must start in ``phases[0].scenario``.
    :param eval_freq: evaluate every this many calls (per env step of the VecEnv, as SB3's EvalCallback).
    :param n_eval_episodes: episodes per evaluation.
    :param log_path: optional folder; ``curriculum.jsonl`` receives one JSON line per evaluation.
    :param deterministic: deterministic evaluation actions.
    :param verbose: 1 prints each evaluation and switch.
    """

    def __init__(
        self,
        eval_env: VecEnv,
        phases: Sequence[CurriculumPhase] = PAPER_PHASES,
        eval_freq: int = 10_000,
        n_eval_episodes: int = 50,
        log_path: str | Path | None = None,
        deterministic: bool = True,
        verbose: int = 1,
    ) -> None:
        super().__init__(verbose)
        if not phases:
            raise ValueError("CurriculumCallback.phases must not be empty")
        if eval_freq < 1 or n_eval_episodes < 1:
            raise ValueError("CurriculumCallback.eval_freq and n_eval_episodes must be >= 1")
        self.eval_env = eval_env
        self.phases = tuple(phases)
        self.eval_freq = eval_freq
        self.n_eval_episodes = n_eval_episodes
        self.deterministic = deterministic
        self.log_path = Path(log_path) if log_path is not None else None
        self.phase_index = 0
        self.history: list[dict[str, Any]] = []

    @property
    def phase(self) -> CurriculumPhase:
        """The current phase."""
        return self.phases[self.phase_index]

    def _init_callback(self) -> None:
        if self.log_path is not None:
            self.log_path.mkdir(parents=True, exist_ok=True)
            log = self.log_path / "curriculum.jsonl"
            if self.history and not log.exists():  # a resumed curriculum: its folder holds the whole history
                log.write_text("".join(json.dumps(record) + "\n" for record in self.history), encoding="utf-8")
        self._switch(self.phase_index)

    def _switch(self, index: int) -> None:
        self.phase_index = index
        phase = self.phases[index]
        self.training_env.env_method("set_scenario", phase.scenario, phase.scenario_kwargs)
        self.eval_env.env_method("set_scenario", phase.scenario, phase.scenario_kwargs)

    def evaluate(self) -> dict[str, float]:
        """One evaluation of the current model: the criterion metrics (:func:`evaluate_episodes` here; a team
        curriculum evaluates win rates instead)."""
        results, _ = evaluate_episodes(self.model, self.eval_env, self.n_eval_episodes, self.deterministic)
        return results

    def _on_step(self) -> bool:
        if self.n_calls % self.eval_freq != 0:
            return True
        results = self.evaluate()
        phase = self.phase
        record = {"timesteps": int(self.num_timesteps), "phase": phase.name, **results}
        for key, value in results.items():
            self.logger.record(f"curriculum/{key}", value)
        self.logger.record("curriculum/phase", self.phase_index + 1)
        advanced = False
        if phase.met(results) and self.phase_index + 1 < len(self.phases):
            self._switch(self.phase_index + 1)
            advanced = True
        record["advanced_to"] = self.phase.name if advanced else None
        self.history.append(record)
        if self.log_path is not None:
            with open(self.log_path / "curriculum.jsonl", "a", encoding="utf-8") as fh:
                fh.write(json.dumps(record) + "\n")
        if self.verbose >= 1:
            msg = ", ".join(f"{k}={v:.3f}" for k, v in results.items())
            switch = f" -> {self.phase.name}" if advanced else ""
            print(f"[curriculum] t={self.num_timesteps} {phase.name}: {msg}{switch}")
        return True

    def state_dict(self) -> dict[str, Any]:
        """JSON-able state (current phase and the evaluation history)."""
        return {"phase_index": self.phase_index, "phases": [asdict(p) for p in self.phases], "history": self.history}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Continue from a :meth:`state_dict`: its phase and history (call before training starts).

        :param state: a :meth:`state_dict` of a callback with the same phases.
        :raises ValueError: the state's phases are not this callback's.
        """
        phases = [asdict(p) for p in self.phases]
        # Through JSON, as a bundle may have stored it: tuples and lists then compare equal.
        if json.loads(json.dumps(state["phases"])) != json.loads(json.dumps(phases)):
            names = [p["name"] for p in state["phases"]]
            raise ValueError(f"curriculum state is for the phases {names}, this curriculum has "
                             f"{[p.name for p in self.phases]}")
        index = int(state["phase_index"])
        if not 0 <= index < len(self.phases):
            raise ValueError(f"curriculum state phase_index {index} is outside 0..{len(self.phases) - 1}")
        self.phase_index = index
        self.history = [dict(record) for record in state["history"]]
