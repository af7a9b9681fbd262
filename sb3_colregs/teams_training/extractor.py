"""TE-SAC's extractor for team observations: the ``kind`` and ``task`` keys join the graph and the ego vector.

The team env's observation (:class:`~sb3_colregs.teams.env.ColregsTeamEnv`) is the single-ship window plus
``kind`` (k, N, 6) — whether each node is the ship itself, a teammate, an opponent, a neutral or the escorted
ship, and out of play — and ``task`` (k, 18), the zone / escorted ship / arena in the observer's body frame.
:class:`~sb3_colregs.nn.TEFeaturesExtractor` reads ``nodes``, ``mask``, ``rules`` and ``ego`` only, so a team
policy built on it could not tell a teammate from an opponent or see the zone. :class:`TeamFeaturesExtractor` is
the same network with the ``kind`` columns appended to each node's features (after the 10 geometric columns the
edge features read, so the GAT's attention sees who is who) and the ``task`` vector appended to ``ego``; the
rest (GAT, rule branch, temporal encoder, the cheaper update passes of :mod:`sb3_colregs.tesac.updates`, which
go through :meth:`prepare`) is unchanged.
"""

from __future__ import annotations

import numpy as np
import torch as th
from gymnasium import spaces

from sb3_colregs.nn.extractor import FrameInputs, TEFeaturesExtractor

__all__ = ["TEAM_KEYS", "TeamFeaturesExtractor"]

#: The keys the team observation adds to the single-ship one.
TEAM_KEYS: tuple[str, ...] = ("kind", "task")


def _merged_space(space: spaces.Dict) -> spaces.Dict:
    """The single-ship layout with ``kind`` inside ``nodes`` and ``task`` inside ``ego``."""
    if not isinstance(space, spaces.Dict) or any(key not in space.spaces for key in ("nodes", "ego", *TEAM_KEYS)):
        raise ValueError(f"observation_space: must be a team env's Dict with keys {TEAM_KEYS} besides the "
                         f"single-ship ones, got {space!r}")
    nodes, ego, kind, task = (space[key] for key in ("nodes", "ego", *TEAM_KEYS))
    if kind.shape[:2] != nodes.shape[:2] or task.shape[0] != ego.shape[0]:
        raise ValueError(f"observation_space: kind {kind.shape} / task {task.shape} do not match nodes "
                         f"{nodes.shape} / ego {ego.shape}")
    merged = dict(space.spaces)
    merged["nodes"] = spaces.Box(-np.inf, np.inf, (*nodes.shape[:2], nodes.shape[2] + kind.shape[2]), np.float32)
    merged["ego"] = spaces.Box(-np.inf, np.inf, (ego.shape[0], ego.shape[1] + task.shape[1]), np.float32)
    for key in TEAM_KEYS:
        del merged[key]
    return spaces.Dict(merged)


class TeamFeaturesExtractor(TEFeaturesExtractor):
    """:class:`~sb3_colregs.nn.TEFeaturesExtractor` on team observations (module docstring).

    :param observation_space: a team env's observation space.
    :param kwargs: :class:`~sb3_colregs.nn.TEFeaturesExtractor` options (e.g. a preset's).
    """

    def __init__(self, observation_space: spaces.Dict, **kwargs: object) -> None:
        super().__init__(_merged_space(observation_space), **kwargs)  # type: ignore[arg-type]
        # SB3 compares the extractor's space with the policy's: keep the team space as the one it was given.
        self._observation_space = observation_space

    def prepare(self, observations: dict[str, th.Tensor]) -> FrameInputs:
        merged = {key: v for key, v in observations.items() if key not in TEAM_KEYS}
        merged["nodes"] = th.cat([observations["nodes"], observations["kind"]], dim=-1)
        merged["ego"] = th.cat([observations["ego"], observations["task"]], dim=-1)
        return super().prepare(merged)
