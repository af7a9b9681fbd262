"""``AdversaryPoolCallback``: the adversary pool (Sec. 3.6) driving the opponents of a team training run.

The callback is the pool's :class:`~sb3_colregs.teams.pool_env.OpponentSource`: every copy of the training
:class:`~sb3_colregs.teams_training.vec_env.TeamVecEnv` (a :class:`~sb3_colregs.teams.pool_env.PoolOpponentEnv`)
asks it for the opponent of each new episode, and it answers with a PFSP pick of the pool
(:meth:`~sb3_colregs.teams.pool.AdversaryPool.pick`). At every episode end it records the learner's result
against the opponent it played (``info["episode_opponent"]``, ``info["outcome"]``), logs
``pool/win_rate/<name>``, ``pool/games/<name>`` and ``pool/prob/<name>`` to the SB3 logger and rewrites the pool's
manifest, so a resumed run (``AdversaryPool.load`` of the same folder) has the same pool.

Every ``snapshot_freq`` learner steps it saves the learning policy into the pool folder (``snapshot_<t>.zip``,
member kind ``"snapshot"``, side ``"any"``), and every ``nemesis_freq`` steps it calls ``nemesis_fn`` to train a
best response to the current learner (:func:`~sb3_colregs.teams_training.nemesis.train_nemesis`; member kind
``"nemesis"``, the opponent's side). Zip members are loaded once (``loader``) and their policies shared by the
copies; a heuristic member is built fresh for every episode (heuristics keep per-episode state).

The first episode of each copy starts when SB3 resets the env in ``learn``, before callbacks exist: call
:meth:`AdversaryPoolCallback.attach` on the env before ``learn`` (the recipe does), or that first episode is
played against the env's default opponent and not recorded.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

from sb3_colregs.teams.pool import AdversaryPool, PoolMember
from sb3_colregs.teams_training.snapshot import SnapshotPolicy
from sb3_colregs.teams_training.vec_env import TeamVecEnv

__all__ = ["AdversaryPoolCallback"]


class AdversaryPoolCallback(BaseCallback):
    """Pick the opponents from an :class:`~sb3_colregs.teams.pool.AdversaryPool` and grow it (module docstring).

    :param pool: the pool (with a directory to keep it on disk and to hold snapshots / nemeses).
    :param snapshot_freq: save a snapshot of the learner every this many timesteps (0: never).
    :param nemesis_freq: train a nemesis every this many timesteps (0: never; needs ``nemesis_fn``).
    :param nemesis_fn: ``(learner_zip, out_zip) -> None``, trains a best response to the learner saved in
        ``learner_zip`` and saves it to ``out_zip``.
    :param loader: ``zip path -> team policy`` for snapshot / nemesis members.
    :param save_pool: rewrite the manifest at every episode end.
    :param verbose: 1 prints each new member.
    """

    def __init__(self, pool: AdversaryPool, snapshot_freq: int = 0, nemesis_freq: int = 0,
                 nemesis_fn: Callable[[Path, Path], None] | None = None,
                 loader: Callable[[Path], Any] = SnapshotPolicy.load, save_pool: bool = True,
                 verbose: int = 0) -> None:
        super().__init__(verbose)
        for name, v in (("snapshot_freq", snapshot_freq), ("nemesis_freq", nemesis_freq)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"{name}: must be an int >= 0, got {v!r}")
        if nemesis_freq and nemesis_fn is None:
            raise ValueError("nemesis_fn: needed when nemesis_freq > 0")
        if (snapshot_freq or nemesis_freq or save_pool) and pool.directory is None:
            raise ValueError("pool: snapshots, nemeses and save_pool need a pool with a directory")
        if not len(pool):
            raise ValueError("pool: has no member")
        self.pool = pool
        self.snapshot_freq, self.nemesis_freq = snapshot_freq, nemesis_freq
        self.nemesis_fn = nemesis_fn
        self.loader = loader
        self.save_pool = save_pool
        self._loaded: dict[str, Any] = {}
        self._next_snapshot = snapshot_freq
        self._next_nemesis = nemesis_freq

    # ------------------------------------------------------------------ the opponent source
    def next_opponent(self, side: str) -> tuple[str, Any]:
        """A PFSP pick of a member that plays ``side`` and its team policy."""
        name = self.pool.pick(side)
        member = self.pool.members[name]
        if member.kind == "heuristic":
            return name, self.pool.policy(name)
        if name not in self._loaded:
            self._loaded[name] = self.pool.policy(name, self.loader)
        return name, self._loaded[name]

    def attach(self, venv: Any) -> None:
        """Make this callback the opponent source of every copy of a :class:`TeamVecEnv` (before ``learn``)."""
        for env in venv.team_envs:
            env.set_source(self)

    # ------------------------------------------------------------------ SB3 hooks
    @property
    def team_vec_env(self) -> TeamVecEnv:
        """The :class:`TeamVecEnv` under the training env (through any ``VecEnvWrapper``)."""
        env = self.training_env
        while not isinstance(env, TeamVecEnv):
            if not hasattr(env, "venv"):
                raise ValueError("training_env: must be a TeamVecEnv (sb3_colregs.teams_training.team_vec_env), "
                                 "possibly wrapped")
            env = env.venv
        return env

    def _init_callback(self) -> None:
        for env in self.team_vec_env.team_envs:
            if env.source is not self:
                env.set_source(self)
        t = int(self.num_timesteps)
        # A resumed run continues the schedule from its step count.
        if self.snapshot_freq:
            self._next_snapshot = (t // self.snapshot_freq + 1) * self.snapshot_freq
        if self.nemesis_freq:
            self._next_nemesis = (t // self.nemesis_freq + 1) * self.nemesis_freq
        if self.save_pool:
            self.pool.save()

    def _on_step(self) -> bool:
        infos, dones = self.locals["infos"], self.locals["dones"]
        n_agents = self.team_vec_env.n_agents
        changed = False
        for col in range(0, len(dones), n_agents):  # one record per copy: its first column
            if not dones[col]:
                continue
            info = infos[col]
            name, outcome = info.get("episode_opponent"), info.get("outcome")
            if name is None or name not in self.pool or outcome is None:
                continue
            self.pool.record(name, outcome)
            changed = True
        if changed:  # every member's numbers, so that each logged row has the whole pool
            probs = self.pool.probabilities()
            for name, member in self.pool.members.items():
                self.logger.record(f"pool/win_rate/{name}", member.win_rate)
                self.logger.record(f"pool/games/{name}", member.games)
                self.logger.record(f"pool/prob/{name}", probs[name])
        t = int(self.num_timesteps)
        if self.snapshot_freq and t >= self._next_snapshot:
            self._next_snapshot += self.snapshot_freq
            self.add_snapshot(t)
            changed = True
        if self.nemesis_freq and t >= self._next_nemesis:
            self._next_nemesis += self.nemesis_freq
            self.add_nemesis(t)
            changed = True
        if changed and self.save_pool:
            self.pool.save()
        return True

    # ------------------------------------------------------------------ growing the pool
    def _save_model(self, file_name: str) -> Path:
        directory = self.pool.directory
        assert directory is not None
        directory.mkdir(parents=True, exist_ok=True)
        final = directory / file_name
        tmp = directory / f".tmp_{file_name}"
        self.model.save(str(tmp))
        os.replace(tmp, final)
        return final

    def add_snapshot(self, t: int) -> PoolMember:
        """Save the learner now and add it to the pool as ``snapshot_<t>``."""
        name = f"snapshot_{t}"
        self._save_model(f"{name}.zip")
        member = self.pool.add(PoolMember(name, "snapshot", f"{name}.zip", "any", t))
        if self.verbose:
            print(f"[pool] t={t} added {name}")
        return member

    def add_nemesis(self, t: int) -> PoolMember:
        """Train a best response to the learner as it is now (``nemesis_fn``) and add it as ``nemesis_<t>``."""
        assert self.nemesis_fn is not None
        learner = self._save_model(f"learner_{t}.zip")
        name = f"nemesis_{t}"
        directory = self.pool.directory
        assert directory is not None
        tmp = directory / f".tmp_{name}.zip"
        self.nemesis_fn(learner, tmp)
        os.replace(tmp, directory / f"{name}.zip")
        learner.unlink()
        side = self.team_vec_env.team_envs[0].opponent_team
        member = self.pool.add(PoolMember(name, "nemesis", f"{name}.zip", side, t))
        if self.verbose:
            print(f"[pool] t={t} added {name} (best response to the learner)")
        return member
