"""The controller factory: every controller of the evaluation harness by name (``--controller KIND``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sb3_colregs.control.base import ClassicalController, Controller, SB3Controller
from sb3_colregs.control.colregs_expert import ColregsExpert
from sb3_colregs.control.dwa import DWAController
from sb3_colregs.control.orca_controller import ORCAController

#: Controller kinds of :func:`load_controller`; the first two need a model file.
LEARNED_KINDS: tuple[str, ...] = ("tesac", "sac")
CLASSICAL_KINDS: tuple[str, ...] = ("orca", "dwa", "colregs")
_CLASSICAL: dict[str, type[ClassicalController]] = {"orca": ORCAController, "dwa": DWAController,
                                                    "colregs": ColregsExpert}
KINDS: tuple[str, ...] = LEARNED_KINDS + CLASSICAL_KINDS

__all__ = ["CLASSICAL_KINDS", "KINDS", "LEARNED_KINDS", "load_controller"]


def _model_file(path: str | Path) -> Path:
    """The existing model file for ``path`` (SB3 also accepts the name without ``.zip``)."""
    p = Path(path)
    for candidate in (p, p.with_name(p.name + ".zip")):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"model file not found: {str(p)!r} (nor {str(p)!r}.zip)")


def load_controller(kind: str, model_path: str | Path | None = None, env: Any = None, **kwargs: Any) -> Controller:
    """Build a controller by name.

    :param kind: ``"tesac"`` (``sb3_colregs.TESAC`` zip), ``"sac"`` (plain SB3 SAC zip, possibly trained on the
        flattened observation), ``"orca"`` (:class:`~sb3_colregs.control.orca_controller.ORCAController`),
        ``"dwa"`` (:class:`~sb3_colregs.control.dwa.DWAController`) or ``"colregs"`` (the rule-based COLREGs
        expert, :class:`~sb3_colregs.control.colregs_expert.ColregsExpert`).
    :param model_path: the model zip (required for tesac/sac, not allowed for the classical controllers).
    :param env: the env the controller will drive (required for tesac/sac: the spaces are checked).
    :param kwargs: configuration passed to the classical controllers (``config=...``).
    :return: the controller.
    :raises ValueError: unknown kind, missing or unexpected model path, incompatible model.
    :raises FileNotFoundError: the model file does not exist.
    """
    key = str(kind).lower()
    if key not in KINDS:
        raise ValueError(f"unknown controller {kind!r}; choose from {list(KINDS)}")
    if key in CLASSICAL_KINDS:
        if model_path is not None:
            raise ValueError(f"controller {key!r} takes no model file, got {str(model_path)!r}")
        return _CLASSICAL[key](**kwargs)
    if model_path is None:
        raise ValueError(f"controller {key!r} needs a model file (--model PATH)")
    if env is None:
        raise ValueError(f"controller {key!r} needs the env to check the model's spaces against")
    path = _model_file(model_path)
    # buffer_size=1: loading must not allocate the training replay buffer (1e6 windows of the paper preset).
    # torch and SB3 are imported here, not at module level: the classical controllers must stay light.
    if key == "tesac":
        from sb3_colregs.tesac import TESAC as cls
    else:
        from stable_baselines3 import SAC as cls
    try:
        model = cls.load(path, device="cpu", buffer_size=1)
    except Exception as exc:
        raise ValueError(f"controller {key!r}: could not load {str(path)!r} as a {cls.__name__} model: {exc}") from exc
    return SB3Controller(model, env, name=key)
