"""Team tasks: escort, area defense and pursuit–evasion as PettingZoo parallel envs (Chen et al. 2025, Sec. 4.1).

Layer 7 (``docs/architecture.md``), beside ``nn``: built on ``envs`` (observation window, reward terms, pooled
compliance), ``navigation`` (one stack per observing ship), ``scenarios`` (islands), ``world`` (several
controlled ships) and ``colregs`` (roles and scoring towards neutrals); no torch.

Entry point: :func:`make_team_env` (``task`` one of :data:`TASKS`, or a registered task id of
:data:`TEAM_ENV_IDS`), returning a :class:`ColregsTeamEnv`. The rules of each task, the observation and the reward
are in :class:`ColregsTeamEnv`'s docstring; layouts in :mod:`sb3_colregs.teams.tasks`; the opponents in
:mod:`sb3_colregs.teams.heuristics` (their land / teammate clearance in :mod:`sb3_colregs.teams.avoidance`) and
the opponent interface in :mod:`sb3_colregs.teams.view`.
"""

from __future__ import annotations

from typing import Any

from sb3_colregs.teams.avoidance import Clearance
from sb3_colregs.teams.env import (
    KINDS,
    OBSERVATION_LAYOUTS,
    OUTCOMES,
    STATUSES,
    TASK_FEATURES,
    ColregsTeamEnv,
    TeamConfig,
    split_observation,
)
from sb3_colregs.teams.heuristics import HEURISTICS, Heuristic, heuristics_for, intercept_point, make_heuristic, steer
from sb3_colregs.teams.metrics import TeamEpisodeMetrics, outcome_rates, wilson_interval
from sb3_colregs.teams.tasks import (
    DEFAULT_SIZES,
    SIDES,
    SIZE_KEYWORDS,
    TASKS,
    TaskParams,
    TeamLayout,
    generate_layout,
    layout_from_ships,
)
from sb3_colregs.teams.view import TeamPolicy, TeamView

#: Registered team task ids → (task, preset keyword arguments). ``make_team_env(id)`` accepts them; the
#: ``-2v2`` ids are the curriculum's phase-3 size (Table 4).
TEAM_ENV_IDS: dict[str, tuple[str, dict[str, Any]]] = {}


def register_team_env(env_id: str, task: str, **kwargs: Any) -> None:
    """Register a task id with preset options (later ``make_team_env(env_id, **more)`` adds to them).

    :raises ValueError: when the id is taken or the task unknown.
    """
    if env_id in TEAM_ENV_IDS or env_id in TASKS:
        raise ValueError(f"env_id: {env_id!r} is already registered")
    if task not in TASKS:
        raise ValueError(f"task: must be one of {TASKS}, got {task!r}")
    TEAM_ENV_IDS[env_id] = (task, dict(kwargs))


register_team_env("ColregsEscort-v0", "escort")
register_team_env("ColregsAreaDefense-v0", "area_defense")
register_team_env("ColregsPursuitEvasion-v0", "pursuit_evasion")
register_team_env("ColregsAreaDefense2v2-v0", "area_defense", n_defenders=2, n_attackers=2)
register_team_env("ColregsEscort2v2-v0", "escort", n_escorts=2, n_attackers=2)
register_team_env("ColregsPursuitEvasion2v2-v0", "pursuit_evasion", n_pursuers=2, n_evaders=2)


def make_team_env(task: str, **kwargs: Any) -> ColregsTeamEnv:
    """A team env: ``task`` is ``"escort"``, ``"area_defense"``, ``"pursuit_evasion"`` or a registered id.

    :param task: task name or id of :data:`TEAM_ENV_IDS`.
    :param kwargs: :class:`ColregsTeamEnv` arguments (``learning_team``, ``opponent``, ``config``, ``layout``),
        :class:`TeamConfig` fields and :class:`TaskParams` fields (team sizes by their task's names:
        ``n_defenders``, ``n_attackers``, ``n_escorts``, ``n_pursuers``, ``n_evaders``).
    :raises ValueError: for an unknown task or option.
    """
    if task in TEAM_ENV_IDS:
        name, preset = TEAM_ENV_IDS[task]
        return ColregsTeamEnv(name, **{**preset, **kwargs})
    if task not in TASKS:
        raise ValueError(f"task: must be one of {TASKS} or a registered id {sorted(TEAM_ENV_IDS)}, got {task!r}")
    return ColregsTeamEnv(task, **kwargs)


__all__ = [
    "DEFAULT_SIZES",
    "HEURISTICS",
    "KINDS",
    "OBSERVATION_LAYOUTS",
    "OUTCOMES",
    "SIDES",
    "SIZE_KEYWORDS",
    "STATUSES",
    "TASKS",
    "TASK_FEATURES",
    "TEAM_ENV_IDS",
    "Clearance",
    "ColregsTeamEnv",
    "Heuristic",
    "TaskParams",
    "TeamConfig",
    "TeamEpisodeMetrics",
    "TeamLayout",
    "TeamPolicy",
    "TeamView",
    "generate_layout",
    "heuristics_for",
    "intercept_point",
    "layout_from_ships",
    "make_heuristic",
    "make_team_env",
    "outcome_rates",
    "register_team_env",
    "split_observation",
    "steer",
    "wilson_interval",
]
