"""The adversary pool (Chen et al. 2025, Sec. 3.6): heuristics, snapshots of the learner and nemesis policies.

An :class:`AdversaryPool` is the list of opponents a learning team trains against, with the learner's recent
results against each, and a *prioritised fictitious self-play* (PFSP) choice of the next opponent: member i is
picked with probability ``w_i / Σ_j w_j``, ::

    w_i = max((1 − win_rate_i) ** p, floor)

where ``win_rate_i`` is the learner's win rate over its last ``window`` episodes against member i (draws and
losses are not wins; a member not yet played has win rate 0, hence the largest weight, so every new member is
tried soon). ``p`` sharpens the focus on the opponents the learner cannot beat yet; the ``floor`` (default 0.05)
keeps an opponent the learner always beats in the mix, so that what was learned against it is not forgotten.

Members are records (:class:`PoolMember`): ``"heuristic"`` (a name of :mod:`sb3_colregs.teams.heuristics`),
``"snapshot"`` (a zip of the learning policy saved during training) or ``"nemesis"`` (a zip of a policy trained
as a best response to a frozen learner). This module is torch-free: :meth:`AdversaryPool.policy` builds a
member's team policy, and a zip member needs a ``loader`` (``path -> team policy``; e.g.
``sb3_colregs.teams_training.SnapshotPolicy.load``).

On disk (:meth:`AdversaryPool.save`, :meth:`AdversaryPool.load`) the pool is a folder with ``pool.json`` (the
members, their results, the options and the state of the pool's generator) and the members' zips; every file is
written to a temporary name and renamed into place (``os.replace``), so a run killed mid-write leaves the previous
manifest intact. A resumed run that loads the folder has the same members, the same statistics and the same next
pick.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sb3_colregs.teams.heuristics import HEURISTICS, make_heuristic
from sb3_colregs.teams.tasks import SIDES

__all__ = ["KINDS", "MANIFEST", "AdversaryPool", "PoolMember", "atomic_write_text", "pfsp_weights"]

#: Member kinds.
KINDS: tuple[str, ...] = ("heuristic", "snapshot", "nemesis")
#: File name of the pool's manifest inside its folder.
MANIFEST = "pool.json"
_RESULTS = ("win", "loss", "draw")


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and ``os.replace``.

    :param path: destination.
    :param text: content (UTF-8).
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def pfsp_weights(win_rates: Sequence[float], p: float = 2.0, floor: float = 0.05) -> np.ndarray:
    """PFSP weights ``max((1 − w) ** p, floor)`` of the learner's win rates (module docstring), unnormalised.

    :param win_rates: the learner's win rate against each member, in [0, 1].
    :param p: exponent, >= 0 (0: uniform).
    :param floor: smallest weight, in (0, 1].
    :raises ValueError: for a rate outside [0, 1] or a bad ``p`` / ``floor``.
    """
    rates = np.asarray(win_rates, dtype=np.float64)
    if rates.ndim != 1 or not np.all((rates >= 0.0) & (rates <= 1.0)):
        raise ValueError(f"win_rates: must be a sequence of numbers in [0, 1], got {win_rates!r}")
    _check_options(p, floor, 1)
    return np.maximum((1.0 - rates) ** p, floor)


def _check_options(p: float, floor: float, window: int) -> None:
    if isinstance(p, bool) or not isinstance(p, (int, float)) or not math.isfinite(p) or p < 0:
        raise ValueError(f"p: must be a finite number >= 0, got {p!r}")
    if isinstance(floor, bool) or not isinstance(floor, (int, float)) or not 0.0 < floor <= 1.0:
        raise ValueError(f"floor: must be in (0, 1], got {floor!r}")
    if isinstance(window, bool) or not isinstance(window, int) or window < 1:
        raise ValueError(f"window: must be an int >= 1, got {window!r}")


@dataclass
class PoolMember:
    """One opponent of the pool and the learner's results against it.

    :param name: unique name (the SB3 logger key ``pool/win_rate/<name>``).
    :param kind: one of :data:`KINDS`.
    :param source: a heuristic name, or the zip's file name inside the pool folder.
    :param side: the side it plays (``"blue"``/``"red"``), or ``"any"`` (a snapshot of the learner, which reads
        the side from its observations' ``is_blue`` task feature).
    :param added_at: learner timesteps when it joined the pool.
    :param recent: the learner's last results against it (``"win"``/``"loss"``/``"draw"``, oldest first).
    :param wins: all-time wins of the learner against it.
    :param losses: all-time losses.
    :param draws: all-time draws.
    """

    name: str
    kind: str
    source: str
    side: str
    added_at: int = 0
    recent: list[str] = field(default_factory=list)
    wins: int = 0
    losses: int = 0
    draws: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or "/" in self.name:
            raise ValueError(f"PoolMember.name: must be a non-empty string without '/', got {self.name!r}")
        if self.kind not in KINDS:
            raise ValueError(f"PoolMember.kind: must be one of {KINDS}, got {self.kind!r}")
        if self.side not in (*SIDES, "any"):
            raise ValueError(f"PoolMember.side: must be one of {(*SIDES, 'any')}, got {self.side!r}")
        if self.kind == "heuristic" and self.source not in HEURISTICS:
            raise ValueError(f"PoolMember.source: unknown heuristic {self.source!r}; known: {sorted(HEURISTICS)}")
        if self.kind != "heuristic" and (not self.source.endswith(".zip") or Path(self.source).name != self.source):
            raise ValueError(f"PoolMember.source: a {self.kind} is a zip file name in the pool folder, got "
                             f"{self.source!r}")
        bad = [r for r in self.recent if r not in _RESULTS]
        if bad:
            raise ValueError(f"PoolMember.recent: results must be in {_RESULTS}, got {bad}")

    @property
    def games(self) -> int:
        """All-time episodes against it."""
        return self.wins + self.losses + self.draws

    @property
    def win_rate(self) -> float:
        """The learner's win rate over :attr:`recent` (0 when not played yet)."""
        return self.recent.count("win") / len(self.recent) if self.recent else 0.0


class AdversaryPool:
    """Opponents of a learning team with PFSP picking and a folder on disk (module docstring).

    :param directory: the pool's folder (created on :meth:`save`); None keeps the pool in memory (no zip members).
    :param p: PFSP exponent, >= 0.
    :param floor: PFSP weight floor, in (0, 1].
    :param window: results kept per member for its win rate.
    :param seed: seed of the pool's own generator (the picks).
    """

    def __init__(self, directory: str | Path | None = None, p: float = 2.0, floor: float = 0.05, window: int = 50,
                 seed: int | None = None) -> None:
        _check_options(p, floor, window)
        self.directory = None if directory is None else Path(directory)
        self.p, self.floor, self.window = float(p), float(floor), int(window)
        self.rng = np.random.default_rng(seed)
        self.members: dict[str, PoolMember] = {}

    # ------------------------------------------------------------------ members
    def __len__(self) -> int:
        return len(self.members)

    def __contains__(self, name: object) -> bool:
        return name in self.members

    @property
    def names(self) -> list[str]:
        """Member names in the order they joined."""
        return list(self.members)

    def add(self, member: PoolMember) -> PoolMember:
        """Add a member (a zip member's file must already be in :attr:`directory`).

        :raises ValueError: for a taken name, or a zip member of an in-memory pool / whose file is missing.
        """
        if member.name in self.members:
            raise ValueError(f"name: {member.name!r} is already in the pool")
        if member.kind != "heuristic":
            if self.directory is None:
                raise ValueError(f"member {member.name!r}: a {member.kind} needs a pool with a directory")
            if not (self.directory / member.source).is_file():
                raise ValueError(f"member {member.name!r}: {self.directory / member.source} does not exist")
        self.members[member.name] = member
        return member

    def add_heuristic(self, heuristic: str, side: str, name: str | None = None, added_at: int = 0) -> PoolMember:
        """Add a heuristic of :mod:`sb3_colregs.teams.heuristics` (named after it by default).

        :raises ValueError: for an unknown heuristic or one that does not play ``side``.
        """
        if heuristic not in HEURISTICS:
            raise ValueError(f"heuristic: unknown {heuristic!r}; known: {sorted(HEURISTICS)}")
        if side not in HEURISTICS[heuristic].sides:
            raise ValueError(f"side: {heuristic!r} does not play {side!r}")
        return self.add(PoolMember(name or heuristic, "heuristic", heuristic, side, added_at))

    def path(self, name: str) -> Path:
        """The zip file of a snapshot or nemesis member.

        :raises ValueError: for a heuristic or an unknown name.
        """
        member = self._member(name)
        if member.kind == "heuristic" or self.directory is None:
            raise ValueError(f"name: {name!r} is a heuristic, it has no file")
        return self.directory / member.source

    def policy(self, name: str, loader: Callable[[Path], Any] | None = None) -> Any:
        """A fresh team policy of a member: the heuristic, or ``loader(zip path)`` for a snapshot / nemesis.

        :raises ValueError: for an unknown name, or a zip member without ``loader``.
        """
        member = self._member(name)
        if member.kind == "heuristic":
            return make_heuristic(member.source)
        if loader is None:
            raise ValueError(f"loader: member {name!r} is a {member.kind} zip; pass a loader (path -> policy)")
        return loader(self.path(name))

    def _member(self, name: str) -> PoolMember:
        if name not in self.members:
            raise ValueError(f"name: {name!r} is not in the pool; members: {self.names}")
        return self.members[name]

    # ------------------------------------------------------------------ statistics and picking
    def record(self, name: str, result: str) -> None:
        """The learner's result (``"win"``/``"loss"``/``"draw"``) of an episode against member ``name``.

        :raises ValueError: for an unknown member or result.
        """
        member = self._member(name)
        if result not in _RESULTS:
            raise ValueError(f"result: must be one of {_RESULTS}, got {result!r}")
        member.recent.append(result)
        del member.recent[:-self.window]
        if result == "win":
            member.wins += 1
        elif result == "loss":
            member.losses += 1
        else:
            member.draws += 1

    def eligible(self, side: str | None = None) -> list[str]:
        """Members that can play ``side`` (None: all)."""
        return [n for n, m in self.members.items() if side is None or m.side in (side, "any")]

    def probabilities(self, side: str | None = None) -> dict[str, float]:
        """The PFSP probability of each member that can play ``side`` (module docstring).

        :raises ValueError: when no member can.
        """
        names = self.eligible(side)
        if not names:
            raise ValueError(f"the pool has no member that plays {side!r}")
        w = pfsp_weights([self.members[n].win_rate for n in names], self.p, self.floor)
        return dict(zip(names, (w / w.sum()).tolist()))

    def pick(self, side: str | None = None) -> str:
        """Draw the next opponent's name from :meth:`probabilities` with the pool's generator."""
        probs = self.probabilities(side)
        names = list(probs)
        cdf = np.cumsum(list(probs.values()))
        i = int(np.searchsorted(cdf, self.rng.random() * cdf[-1], side="right"))
        return names[min(i, len(names) - 1)]

    def win_rates(self) -> dict[str, float]:
        """The learner's recent win rate against each member."""
        return {n: m.win_rate for n, m in self.members.items()}

    # ------------------------------------------------------------------ disk
    def state_dict(self) -> dict[str, Any]:
        """JSON-able state: options, members with their results, the generator's state."""
        return {"p": self.p, "floor": self.floor, "window": self.window,
                "rng": self.rng.bit_generator.state, "members": [asdict(m) for m in self.members.values()]}

    def save(self) -> Path:
        """Write ``pool.json`` into :attr:`directory` atomically (the zips are written by whoever adds them).

        :return: the manifest's path.
        :raises ValueError: for an in-memory pool.
        """
        if self.directory is None:
            raise ValueError("directory: an in-memory pool cannot be saved")
        self.directory.mkdir(parents=True, exist_ok=True)
        path = self.directory / MANIFEST
        atomic_write_text(path, json.dumps(self.state_dict(), indent=1))
        return path

    @classmethod
    def load(cls, directory: str | Path) -> AdversaryPool:
        """The pool saved in ``directory`` (same members, statistics and next pick).

        :raises ValueError: when the folder has no manifest or a member's zip is missing.
        """
        directory = Path(directory)
        path = directory / MANIFEST
        if not path.is_file():
            raise ValueError(f"directory: {directory} has no {MANIFEST}")
        state = json.loads(path.read_text(encoding="utf-8"))
        pool = cls(directory, state["p"], state["floor"], state["window"])
        pool.rng.bit_generator.state = state["rng"]
        for m in state["members"]:
            pool.add(PoolMember(**m))
        return pool
