"""A saved SB3 policy as a team policy: the snapshot and nemesis members of the adversary pool.

:class:`SnapshotPolicy` follows the team-policy interface of :mod:`sb3_colregs.teams.view` with
``needs_observations = True``: the team env then builds the graph-window observation of each of the policy's
ships, and :meth:`SnapshotPolicy.act` returns ``model.predict`` of them (one batch for the whole team,
deterministic by default). The policy reads its side from the observation (``task`` feature ``is_blue``), so a
snapshot of the learner can play either side; on an asymmetric task a snapshot playing the side it was not
trained on is out of its training distribution, which the pool's win-rate weighting then tells.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sb3_colregs.teams.view import TeamView

__all__ = ["SnapshotPolicy", "load_model"]


def load_model(path: str | Path, device: str = "cpu") -> Any:
    """Load a TE-SAC / SAC zip for acting only (a one-slot replay buffer).

    :param path: the zip.
    :param device: torch device.
    """
    from sb3_colregs.tesac import TESAC

    return TESAC.load(str(path), device=device, buffer_size=1)


class SnapshotPolicy:
    """A team policy that acts with an SB3 model's ``predict`` on the team's observations (module docstring).

    :param model: anything with SB3's ``predict`` (batched ``Dict`` observations → actions).
    :param deterministic: deterministic actions.
    :param name: label (``repr`` and logs).
    """

    needs_observations = True

    def __init__(self, model: Any, deterministic: bool = True, name: str = "snapshot") -> None:
        if not callable(getattr(model, "predict", None)):
            raise ValueError(f"model: must have predict(observation), got {model!r}")
        self.model = model
        self.deterministic = bool(deterministic)
        self.name = name

    @classmethod
    def load(cls, path: str | Path, deterministic: bool = True) -> SnapshotPolicy:
        """The policy of a saved zip (:func:`load_model`), named after the file."""
        return cls(load_model(path), deterministic, Path(path).stem)

    def __repr__(self) -> str:
        return f"SnapshotPolicy({self.name!r})"

    def act(self, view: TeamView, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """``model.predict`` of every ship's observation, as one batch (``rng`` unused: the model has its own)."""
        if view.observations is None:
            raise ValueError("view.observations: a SnapshotPolicy needs the team's observations "
                             "(the env provides them for a policy with needs_observations)")
        if not view.agents:
            return {}
        keys = view.observations[view.agents[0]].keys()
        batch = {k: np.stack([view.observations[a][k] for a in view.agents]) for k in keys}
        actions, _ = self.model.predict(batch, deterministic=self.deterministic)
        return {a: np.asarray(actions[i], dtype=np.float64) for i, a in enumerate(view.agents)}
