"""The team env as a Stable-Baselines3 ``VecEnv``: SuperSuit's PettingZoo → vector-env route, with seeding mended.

``supersuit.pettingzoo_env_to_vec_env_v1`` turns a :class:`~sb3_colregs.teams.env.ColregsTeamEnv` into a vector
env with one column per learning agent (so one SB3 policy is shared by the whole team: parameter sharing), and
``supersuit.concat_vec_envs_v1(..., base_class="stable_baselines3")`` stacks copies and wraps them for SB3. The
``Dict`` observations pass through unchanged (SuperSuit concatenates each key). One thing breaks with SB3 2.x: an
algorithm built with ``seed=`` calls ``env.seed(seed)``, which SuperSuit's wrapper forwards to its ``ConcatVecEnv``,
which has no ``seed`` (``AttributeError``). :func:`sb3_team_vec_env` returns the same wrapper with ``seed``
mended: it keeps the seed for the next ``reset``, which SuperSuit passes on as ``seed + i`` to copy i.

This module imports SuperSuit and SB3 (hence torch); ``import sb3_colregs.teams`` does not import it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import supersuit as ss
from supersuit.vector.sb3_vector_wrapper import SB3VecEnvWrapper

__all__ = ["SeededSB3VecEnv", "sb3_team_vec_env"]


class SeededSB3VecEnv(SB3VecEnvWrapper):
    """SuperSuit's SB3 wrapper whose ``seed`` seeds the next ``reset`` (module docstring)."""

    def __init__(self, venv: Any) -> None:
        super().__init__(venv)
        self._next_seed: int | None = None

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        self._next_seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        if seed is not None:
            self._next_seed = seed
        observations, self.reset_infos = self.venv.reset(seed=self._next_seed, options=options)
        self._next_seed = None
        return observations


def sb3_team_vec_env(env: Any, n_copies: int = 1) -> SeededSB3VecEnv:
    """A team env as an SB3 ``VecEnv`` of ``n_copies × len(env.possible_agents)`` columns (module docstring).

    :param env: a :class:`~sb3_colregs.teams.env.ColregsTeamEnv` (copies are cloudpickled from it).
    :param n_copies: env copies stepped in this process, >= 1.
    :raises ValueError: when ``n_copies`` is not a positive int.
    """
    if isinstance(n_copies, bool) or not isinstance(n_copies, int) or n_copies < 1:
        raise ValueError(f"n_copies: must be an int >= 1, got {n_copies!r}")
    venv = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(env), n_copies, num_cpus=0,
                                 base_class="stable_baselines3")
    return SeededSB3VecEnv(venv.venv)
