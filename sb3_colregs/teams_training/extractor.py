"""TE-SAC's extractor for team observations of either layout (``TeamConfig.observation``).

The team env's observation (:class:`~sb3_colregs.teams.env.ColregsTeamEnv`) is the single-ship window plus the
team facts: per node its kind (the ship itself, a teammate, an opponent, a neutral, the escorted ship; out of
play) and per frame the task features (zone / escorted ship / arena in the observer's body frame, team status).
In the ``"packed"`` layout (the env's default) they are already columns of ``nodes`` and ``ego``, which
:class:`~sb3_colregs.nn.TEFeaturesExtractor` reads as they are; in the ``"keys"`` layout they are two extra keys,
``kind`` (k, N, 6) and ``task`` (k, 18), which it would ignore — a policy that cannot tell a teammate from an
opponent or see the zone. :class:`TeamFeaturesExtractor` takes both: with the two keys it appends ``kind`` to each
node's columns (after the 10 geometric ones the edge features read) and ``task`` to ``ego`` — the packed layout's
order, so both layouts give the same features with the same weights — and otherwise it is the plain extractor.
The rest (GAT, rule branch, temporal encoder, the cheaper update passes of :mod:`sb3_colregs.tesac.updates`,
which go through :meth:`prepare`) is unchanged.
"""

from __future__ import annotations

import numpy as np
import torch as th
from gymnasium import spaces

from sb3_colregs.nn.extractor import FrameInputs, TEFeaturesExtractor

__all__ = ["TEAM_KEYS", "TeamFeaturesExtractor"]

#: The keys the ``"keys"`` layout adds to the single-ship observation.
TEAM_KEYS: tuple[str, ...] = ("kind", "task")


def _merged_space(space: spaces.Dict) -> spaces.Dict:
    """The packed layout of a ``"keys"`` space (``kind`` inside ``nodes``, ``task`` inside ``ego``); a space
    without those keys is returned as it is."""
    if not isinstance(space, spaces.Dict) or not all(key in space.spaces for key in ("nodes", "ego")):
        raise ValueError(f"observation_space: must be a team env's Dict observation space, got {space!r}")
    present = [key in space.spaces for key in TEAM_KEYS]
    if not any(present):
        return space
    if not all(present):
        raise ValueError(f"observation_space: has only some of the keys {TEAM_KEYS}")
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
    """:class:`~sb3_colregs.nn.TEFeaturesExtractor` on team observations of either layout (module docstring).

    :param observation_space: a team env's observation space.
    :param kwargs: :class:`~sb3_colregs.nn.TEFeaturesExtractor` options (e.g. a preset's).
    """

    def __init__(self, observation_space: spaces.Dict, **kwargs: object) -> None:
        super().__init__(_merged_space(observation_space), **kwargs)  # type: ignore[arg-type]
        self.keys_layout = all(key in observation_space.spaces for key in TEAM_KEYS)
        # SB3 compares the extractor's space with the policy's: keep the team space as the one it was given.
        self._observation_space = observation_space

    def prepare(self, observations: dict[str, th.Tensor]) -> FrameInputs:
        if not self.keys_layout:
            return super().prepare(observations)
        merged = {key: v for key, v in observations.items() if key not in TEAM_KEYS}
        merged["nodes"] = th.cat([observations["nodes"], observations["kind"]], dim=-1)
        merged["ego"] = th.cat([observations["ego"], observations["task"]], dim=-1)
        return super().prepare(merged)
