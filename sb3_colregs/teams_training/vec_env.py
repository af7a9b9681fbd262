"""The team env as the SB3 ``VecEnv`` TE-SAC trains on: one column per learning agent (parameter sharing).

:func:`team_vec_env` builds ``n_copies`` team envs, each wrapped in
:class:`~sb3_colregs.teams.pool_env.PoolOpponentEnv`, and converts them with SuperSuit
(:func:`sb3_colregs.teams.vector.sb3_team_vec_env`): column ``c`` is agent ``c % n_agents`` of copy
``c // n_agents``, and one SB3 policy acts for all of them. Each column is one agent's own stream of windows, so
TE-SAC's frame replay buffer (one column per agent) chains each agent's frames separately; all agents of a copy
end their episode together (the team env's rule) and SuperSuit resets the copy in the same step.

:class:`TeamVecEnv` adds what SB3 needs on top of SuperSuit's wrapper:

- ``info["TimeLimit.truncated"]`` on a time-limit end (SuperSuit folds terminations and truncations into one done
  flag; SB3's replay buffer bootstraps through a truncation only when this key says so, and
  :func:`~sb3_colregs.tesac.buffers.priority_level` does not count a truncation as a key event);
- ``env_method`` / ``get_attr`` / ``set_attr`` reaching the team envs (SuperSuit's ``ConcatVecEnv`` has none: the
  working route is ``ConcatVecEnv.vec_envs[i].par_env``, the wrapped ParallelEnv of copy i); a call runs once per
  copy and its result is repeated for that copy's columns;
- :attr:`TeamVecEnv.team_envs`, the copies themselves.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from sb3_colregs.teams import make_team_env
from sb3_colregs.teams.pool_env import PoolOpponentEnv
from sb3_colregs.teams.vector import SeededSB3VecEnv, sb3_team_vec_env

__all__ = ["TeamVecEnv", "team_vec_env"]


class TeamVecEnv(SeededSB3VecEnv):
    """SuperSuit's SB3 wrapper of team envs with truncation flags and a route to the envs (module docstring)."""

    @property
    def team_envs(self) -> list[Any]:
        """The wrapped ParallelEnv of each copy (a :class:`PoolOpponentEnv` for :func:`team_vec_env`)."""
        return [v.par_env for v in self.venv.vec_envs]

    @property
    def n_agents(self) -> int:
        """Columns per copy."""
        return self.num_envs // len(self.venv.vec_envs)

    def _copies(self, indices: Any) -> list[int]:
        cols = range(self.num_envs) if indices is None else ([indices] if isinstance(indices, int) else indices)
        return sorted({int(c) // self.n_agents for c in cols})

    def _per_column(self, results: dict[int, Any], indices: Any) -> list[Any]:
        cols = range(self.num_envs) if indices is None else ([indices] if isinstance(indices, int) else indices)
        return [results[int(c) // self.n_agents] for c in cols]

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any
                   ) -> list[Any]:
        envs = self.team_envs
        results = {i: getattr(envs[i], method_name)(*method_args, **method_kwargs) for i in self._copies(indices)}
        return self._per_column(results, indices)

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        if attr_name == "render_mode":
            return [None] * self.num_envs
        envs = self.team_envs
        return self._per_column({i: getattr(envs[i], attr_name) for i in self._copies(indices)}, indices)

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        envs = self.team_envs
        for i in self._copies(indices):
            setattr(envs[i], attr_name, value)

    def step_wait(self) -> tuple[Any, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        observations, rewards, terminations, truncations, infos = self.venv.step_wait()
        terms = np.asarray(terminations, dtype=bool)
        truncs = np.asarray(truncations, dtype=bool)
        for info, term, trunc in zip(infos, terms, truncs):
            if trunc and not term:
                info["TimeLimit.truncated"] = True
        return observations, rewards, terms | truncs, infos


def team_vec_env(task: str, n_copies: int = 1, opponent: Any = None, seed: int | None = None,
                 **kwargs: Any) -> TeamVecEnv:
    """``n_copies`` team envs of ``task`` as one :class:`TeamVecEnv` (module docstring).

    :param task: a task or registered id (:func:`~sb3_colregs.teams.make_team_env`).
    :param n_copies: env copies, >= 1.
    :param opponent: the opponent until a source is set (default: the env's).
    :param seed: if given, the first reset is seeded (copy i gets ``seed + i``).
    :param kwargs: further :func:`~sb3_colregs.teams.make_team_env` options (team sizes, ``learning_team``, ...).
    """
    env = PoolOpponentEnv(make_team_env(task, opponent=opponent, **kwargs))
    venv = sb3_team_vec_env(env, n_copies)
    out = TeamVecEnv(venv.venv)
    if seed is not None:
        out.seed(seed)
    return out


def columns_of(venv: TeamVecEnv, copy: int) -> Sequence[int]:
    """The VecEnv columns of copy ``copy``."""
    return range(copy * venv.n_agents, (copy + 1) * venv.n_agents)
