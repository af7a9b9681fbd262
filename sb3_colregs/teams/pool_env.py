"""A team env whose opponent is picked anew at every reset, from an *opponent source* (e.g. the adversary pool).

Vector envs reset a finished episode inside their ``step`` (SuperSuit's ``MarkovVectorEnv`` does), so an
opponent set from outside after an episode ends would only take over one episode late. :class:`PoolOpponentEnv`
asks its source for the opponent inside ``reset`` instead, so every episode has its own pick. A source is any
object with ``next_opponent(side) -> (name, team policy)``; the pool's callback
(:class:`~sb3_colregs.teams_training.AdversaryPoolCallback`) is one.

Info keys it adds: ``info[agent]["opponent"]`` at reset (the name of this episode's opponent) and
``info[agent]["episode_opponent"]`` at the last step of an episode (the name it was played against; a separate key
because SuperSuit merges the reset's infos of the next episode into the last step's).
"""

from __future__ import annotations

from typing import Any, Protocol

from pettingzoo.utils.wrappers import BaseParallelWrapper

__all__ = ["OpponentSource", "PoolOpponentEnv"]


class OpponentSource(Protocol):
    """Gives the opponent of the next episode."""

    def next_opponent(self, side: str) -> tuple[str, Any]:
        """:param side: the side the opponent plays. :return: its name and a team policy."""
        ...


class PoolOpponentEnv(BaseParallelWrapper):
    """A :class:`~sb3_colregs.teams.env.ColregsTeamEnv` whose opponent comes from a source at each reset.

    Without a source (or with ``options["opponent"]`` given to ``reset``) it behaves as the wrapped env.

    :param env: the team env.
    :param source: the opponent source (module docstring), or None.
    """

    def __init__(self, env: Any, source: OpponentSource | None = None) -> None:
        super().__init__(env)
        self.source = source
        self.opponent_name: str | None = None

    def set_source(self, source: OpponentSource | None) -> None:
        """The source of the opponents from the next reset on (None: keep the env's current opponent)."""
        if source is not None and not callable(getattr(source, "next_opponent", None)):
            raise ValueError(f"source: must have next_opponent(side), got {source!r}")
        self.source = source

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, Any], dict[str, Any]]:
        options = dict(options or {})
        if options.get("opponent") is None and self.source is not None:
            self.opponent_name, options["opponent"] = self.source.next_opponent(self.env.opponent_team)
        elif options.get("opponent") is not None:
            given = options["opponent"]
            self.opponent_name = given if isinstance(given, str) else type(given).__name__
        obs, infos = self.env.reset(seed=seed, options=options)
        for info in infos.values():
            info["opponent"] = self.opponent_name
        return obs, infos

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        if not self.env.agents:
            for info in infos.values():
                info["episode_opponent"] = self.opponent_name
        return obs, rewards, terms, truncs, infos
