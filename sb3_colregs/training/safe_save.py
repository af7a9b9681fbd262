"""Saving that never leaves a broken file, and stopping on SIGTERM as on Ctrl-C.

:func:`atomic_save` writes a model to a temporary file in the target's folder and renames it over the target
(``os.replace`` is atomic on POSIX and Windows within one file system), so an interrupt during a save leaves the
previous file intact, never a truncated zip that ``SAC.load`` refuses. The callbacks here are SB3's checkpoint
and best-model savers built on it. :func:`sigterm_as_interrupt` turns SIGTERM (``timeout``, ``docker stop``, batch
schedulers) into :class:`TrainingTerminated`, which the recipe handles like ``KeyboardInterrupt``.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

__all__ = ["AtomicCheckpointCallback", "SaveBestModel", "TrainingTerminated", "atomic_save", "sigterm_as_interrupt"]


class TrainingTerminated(BaseException):
    """SIGTERM arrived during training (a BaseException, like KeyboardInterrupt, so ``except Exception`` in
    library code does not swallow it)."""


def atomic_save(model: Any, path: str | Path) -> Path:
    """``model.save(path)`` through a temporary file and a rename.

    :param model: an SB3 model.
    :param path: the target ``.zip``.
    :return: the path written.
    """
    path = Path(path)
    if path.suffix != ".zip":
        path = path.with_name(path.name + ".zip")
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.zip")
    try:
        model.save(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Inside the block, SIGTERM raises :class:`TrainingTerminated` (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise TrainingTerminated(f"signal {signum} (SIGTERM)")

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class AtomicCheckpointCallback(BaseCallback):
    """SB3's ``CheckpointCallback`` (``<prefix>_<steps>_steps.zip`` every ``save_freq`` calls), saved atomically.

    :param save_freq: save every this many calls (vector-env steps).
    :param save_path: the folder.
    :param name_prefix: file name prefix.
    """

    def __init__(self, save_freq: int, save_path: str | Path, name_prefix: str = "rl_model", verbose: int = 0):
        super().__init__(verbose)
        self.save_freq = int(save_freq)
        self.save_path = Path(save_path)
        self.name_prefix = name_prefix

    def _init_callback(self) -> None:
        self.save_path.mkdir(parents=True, exist_ok=True)

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0:
            path = atomic_save(self.model, self.save_path / f"{self.name_prefix}_{self.num_timesteps}_steps.zip")
            if self.verbose:
                print(f"Saving model checkpoint to {path}")
        return True


class SaveBestModel(BaseCallback):
    """``callback_on_new_best`` of an ``EvalCallback``: writes ``best_model.zip`` atomically.

    :param save_path: the folder.
    """

    def __init__(self, save_path: str | Path, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.save_path = Path(save_path)

    def _on_step(self) -> bool:
        path = atomic_save(self.model, self.save_path / "best_model.zip")
        if self.verbose:
            print(f"New best mean reward: saved {path}")
        return True
