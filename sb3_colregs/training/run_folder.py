"""The folder of one training run, ``<root>/<env_id>_<n>``, and the versions recorded in its ``config.yml``."""

from __future__ import annotations

import platform
from pathlib import Path

import gymnasium as gym
import numpy as np

import sb3_colregs

__all__ = ["next_run_dir", "versions"]


def next_run_dir(root: Path, env_id: str) -> Path:
    """Create and return ``root/<env_id>_<n>`` with ``n`` one more than the largest existing run number.

    :param root: folder of the runs of one algorithm (created if missing).
    :param env_id: env id, the run folder's prefix.
    """
    root.mkdir(parents=True, exist_ok=True)
    numbers = [int(p.name.rsplit("_", 1)[1]) for p in root.glob(f"{env_id}_*") if p.name.rsplit("_", 1)[1].isdigit()]
    run = root / f"{env_id}_{1 + max(numbers or [0])}"
    run.mkdir()
    return run


def versions() -> dict[str, str]:
    """Versions of the packages that determine a run's result (imports torch and SB3)."""
    import stable_baselines3
    import torch

    found = {
        "sb3_colregs": sb3_colregs.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "gymnasium": gym.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }
    return {k: str(v) for k, v in found.items()}
