"""Checkpoints shipped with the package, each a SB3 ``.zip`` with a JSON card beside it.

A card (``<name>.json``) records how the checkpoint was made and what it measured: the training command, the
training time, the held-out evaluation command and its result. Load a checkpoint with plain SB3 or with TESAC::

    from stable_baselines3 import SAC
    from sb3_colregs.pretrained import checkpoint_path

    model = SAC.load(checkpoint_path("tesac_static_cpu"), buffer_size=1)   # inference
    # or sb3_colregs.TESAC.load(...) to continue training with prioritized replay

``python -m sb3_colregs.evaluate --controller tesac --model $(python -c "from sb3_colregs.pretrained import
checkpoint_path; print(checkpoint_path('tesac_static_cpu'))") --env ColregsStatic-v0`` evaluates it.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = ["available", "card", "checkpoint_path"]


def _folder() -> Path:
    return Path(str(resources.files(__name__)))


def available() -> list[str]:
    """:return: names of the shipped checkpoints, sorted."""
    return sorted(p.stem for p in _folder().glob("*.zip"))


def checkpoint_path(name: str) -> Path:
    """Path of a shipped checkpoint.

    :param name: checkpoint name without ``.zip`` (see :func:`available`).
    :return: the ``.zip`` path, which ``SAC.load`` / ``TESAC.load`` take.
    :raises ValueError: for an unknown name (the message lists the known ones).
    """
    path = _folder() / f"{name}.zip"
    if not path.is_file():
        raise ValueError(f"unknown pretrained checkpoint {name!r}; available: {available()}")
    return path


def card(name: str) -> dict[str, Any]:
    """The JSON card of a shipped checkpoint (training command and time, evaluation command and result).

    :param name: checkpoint name (see :func:`available`).
    :return: the parsed card.
    """
    checkpoint_path(name)
    return json.loads((_folder() / f"{name}.json").read_text(encoding="utf-8"))
