"""Who plays a team evaluation: the learners and opponents named on the command line, checked before any episode.

A *learner* (``--controller``) drives the learning team: ``random`` (uniform random actions,
:class:`~sb3_colregs.teams_training.evaluation.RandomTeamPolicy`), a heuristic that plays the learning side of
the task (:func:`~sb3_colregs.teams.heuristics_for`), a model zip (played by
:class:`~sb3_colregs.teams_training.snapshot.SnapshotPolicy`), or ``tesac`` / ``sac`` with its zip from ``--model``.
An *opponent* (``--opponents``) is a heuristic of the other side or a model zip. Every name is checked here, and
every model is loaded and its observation space compared with the team env's, so that a typo, a heuristic of the
wrong side, a single-ship controller (``orca``, ``dwa``, ``colregs``) or a model trained on the other observation
layout fails with a clear message before the first episode.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sb3_colregs.control.factory import CLASSICAL_KINDS, LEARNED_KINDS
from sb3_colregs.teams import HEURISTICS, heuristics_for, make_heuristic
from sb3_colregs.teams_training.evaluation import RandomTeamPolicy
from sb3_colregs.teams_training.snapshot import SnapshotPolicy, load_model

__all__ = ["TeamSpec", "check_observation_space", "resolve_learners", "resolve_opponents"]


@dataclass(frozen=True)
class TeamSpec:
    """One learner or opponent.

    :param label: its name in the tables and file names.
    :param kind: ``"random"``, ``"heuristic"`` or ``"model"``.
    :param value: the heuristic name or the model path (``"random"`` for the baseline).
    """

    label: str
    kind: str
    value: str

    def factory(self, models: dict[str, Any]) -> Callable[[], Any]:
        """A builder of a fresh team policy of this spec (a model is loaded once, into ``models``, and shared)."""
        if self.kind == "random":
            return lambda: RandomTeamPolicy(0)
        if self.kind == "heuristic":
            return lambda: make_heuristic(self.value)
        if self.value not in models:
            models[self.value] = load_model(self.value)
        model = models[self.value]
        return lambda: SnapshotPolicy(model, True, self.label)


def _labels(specs: list[tuple[str, str]]) -> list[TeamSpec]:
    out: list[TeamSpec] = []
    taken: set[str] = set()
    for kind, value in specs:
        base = Path(value).stem if kind == "model" else value
        label, i = base, 2
        while label in taken:
            label, i = f"{base}-{i}", i + 1
        taken.add(label)
        out.append(TeamSpec(label, kind, value))
    return out


def _model(path: str, what: str) -> tuple[str, str]:
    if not Path(path).is_file():
        raise ValueError(f"{what}: model file not found: {path!r}")
    return "model", path


def resolve_learners(controllers: Sequence[str], models: Sequence[str], task: str, side: str) -> list[TeamSpec]:
    """The learners of ``--controller`` (and ``--model``), checked (module docstring).

    :param controllers: the ``--controller`` values.
    :param models: the ``--model`` values: one per ``tesac`` / ``sac`` controller, in order.
    :param task: the team task.
    :param side: the learning side (``"blue"`` / ``"red"``).
    :raises ValueError: naming the bad value and what is accepted.
    """
    if not controllers:
        raise ValueError("give at least one --controller: random, a heuristic of the learning side, or a model zip")
    own = heuristics_for(task, side)
    n_learned = sum(c.lower() in LEARNED_KINDS for c in controllers)
    if len(models) != n_learned:
        raise ValueError(f"{n_learned} tesac/sac --controller but {len(models)} --model; on a team env give one "
                         "--model per tesac/sac controller, in order (or give the model zip as the --controller)")
    it = iter(models)
    specs: list[tuple[str, str]] = []
    for c in controllers:
        key = c.lower()
        if key == "random":
            specs.append(("random", "random"))
        elif key in LEARNED_KINDS:
            specs.append(_model(next(it), f"--controller {c}"))
        elif key in CLASSICAL_KINDS:
            raise ValueError(f"controller {c!r} is a single-ship controller; on the team task {task!r} give a team "
                             f"learner: random, a heuristic of the {side} side ({', '.join(own)}) or a model zip")
        elif c.endswith(".zip"):
            specs.append(_model(c, "--controller"))
        elif c in HEURISTICS:
            if c not in own:
                raise ValueError(f"controller {c!r}: the heuristic does not play the learning ({side}) side of "
                                 f"{task!r}; heuristics of that side: {', '.join(own)}")
            specs.append(("heuristic", c))
        else:
            raise ValueError(f"unknown controller {c!r} for the team task {task!r}; give random, a heuristic of the "
                             f"{side} side ({', '.join(own)}), a model zip, or tesac/sac with --model")
    return _labels(specs)


def resolve_opponents(names: Sequence[str], task: str, side: str) -> list[TeamSpec]:
    """The opponents of ``--opponents``, checked (module docstring).

    :param names: heuristic names of the opponent side or model zips.
    :param task: the team task.
    :param side: the opponent side.
    :raises ValueError: for an empty list, a duplicate, or a name that is neither.
    """
    theirs = heuristics_for(task, side)
    if not names:
        raise ValueError(f"give at least one opponent: a heuristic of the {side} side ({', '.join(theirs)}) or a "
                         "model zip")
    dup = sorted({n for n in names if list(names).count(n) > 1})
    if dup:
        raise ValueError(f"--opponents has duplicates: {dup}")
    specs: list[tuple[str, str]] = []
    for n in names:
        if n.endswith(".zip"):
            specs.append(_model(n, "--opponents"))
        elif n in theirs:
            specs.append(("heuristic", n))
        else:
            why = "plays the other side" if n in HEURISTICS else "is not a heuristic"
            raise ValueError(f"unknown opponent {n!r} ({why}) for the {side} side of {task!r}; choose from "
                             f"{', '.join(theirs)} or a model zip")
    return _labels(specs)


def check_observation_space(model: Any, env: Any, what: str) -> None:
    """Raise a ``ValueError`` unless the model's observation space has the env's keys and shapes.

    :param model: a loaded SB3 model.
    :param env: the team env (its agents' observation space).
    :param what: the model's name in the message.
    """
    want = env.observation_space(env.possible_agents[0])
    have = model.observation_space
    shapes = {k: getattr(s, "shape", None) for k, s in getattr(have, "spaces", {}).items()}
    expected = {k: s.shape for k, s in want.spaces.items()}
    if shapes != expected:
        layout = getattr(getattr(env, "config", None), "observation", "?")
        raise ValueError(f"{what}: the model's observation space {shapes} is not the team env's {expected} "
                         f"(observation layout {layout!r}); the team env takes --opt observation=keys or "
                         "observation=packed, and window / max_vessels as the model was trained with")
