"""Nemesis policies (Sec. 3.6): a short TE-SAC training of the opponent side against the frozen learner.

:func:`train_nemesis` loads the learner's zip as a :class:`~sb3_colregs.teams_training.snapshot.SnapshotPolicy`
(deterministic, its weights frozen: it only predicts), puts it inside a team env as the opponent of the *other*
side, and trains a fresh TE-SAC for that side (one shared policy, one column per ship, as the learner's run) for
``total_timesteps``: a best response to the learner as it is now, which then joins the adversary pool. The
budget is the caller's; on the 2-core machine a nemesis of a few thousand steps is a small but real one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["train_nemesis"]


def train_nemesis(learner: str | Path, out: str | Path, task: str, total_timesteps: int, seed: int = 0,
                  preset: str = "cpu", env_kwargs: dict[str, Any] | None = None,
                  sac_overrides: dict[str, Any] | None = None) -> Any:
    """Train a best response to the learner saved in ``learner`` and save it to ``out`` (module docstring).

    :param learner: the learner's zip.
    :param out: the nemesis zip to write.
    :param task: team task or registered id (the learner's).
    :param total_timesteps: the nemesis's training timesteps, >= 1.
    :param seed: seed of its env and model.
    :param preset: network preset.
    :param env_kwargs: :func:`~sb3_colregs.teams.make_team_env` options of the learner's env (``learning_team``
        is the learner's side; the nemesis plays the other one).
    :param sac_overrides: TESAC arguments over :func:`~sb3_colregs.teams_training.recipe.team_sac_kwargs`.
    :return: the trained nemesis model.
    :raises ValueError: for a bad ``total_timesteps``.
    """
    from sb3_colregs.teams import make_team_env
    from sb3_colregs.teams_training.recipe import team_sac_kwargs
    from sb3_colregs.teams_training.snapshot import SnapshotPolicy
    from sb3_colregs.teams_training.vec_env import team_vec_env
    from sb3_colregs.tesac import TESAC

    if isinstance(total_timesteps, bool) or not isinstance(total_timesteps, int) or total_timesteps < 1:
        raise ValueError(f"total_timesteps: must be an int >= 1, got {total_timesteps!r}")
    kwargs = dict(env_kwargs or {})
    learner_side = kwargs.pop("learning_team", "blue")
    frozen = SnapshotPolicy.load(learner)
    side = make_team_env(task, opponent="hold_course", learning_team=learner_side, **kwargs).opponent_team
    venv = team_vec_env(task, 1, opponent=frozen, seed=seed, learning_team=side, **kwargs)
    model = TESAC("MultiInputPolicy", venv, seed=seed, verbose=0, **team_sac_kwargs(preset, **(sac_overrides or {})))
    model.learn(total_timesteps)
    model.save(str(out))
    return model
