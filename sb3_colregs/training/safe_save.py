"""Saving that never leaves a broken file, and stopping on Ctrl-C or SIGTERM at a point worth saving.

:func:`atomic_save` writes a model to a temporary file in the target's folder and renames it over the target
(``os.replace`` is atomic on POSIX and Windows within one file system), so an interrupt during a save leaves the
previous file intact, never a truncated zip that ``SAC.load`` refuses; :func:`atomic_write` is the same discipline
for any file (the resume bundles of :mod:`sb3_colregs.training.resume`). The callbacks here are SB3's checkpoint
and best-model savers built on it.

Stopping: :class:`InterruptGuard` turns SIGTERM (``timeout``, ``docker stop``, batch schedulers) into
:class:`TrainingTerminated`, which the recipe handles like ``KeyboardInterrupt``. While ``learn`` runs (its
:meth:`InterruptGuard.callback` is in the callback list) the first Ctrl-C or SIGTERM only asks to stop: training
goes on to the end of the current rollout and its gradient steps (a running evaluation included) and the exception
is raised at the next rollout start, where the model, the replay buffer, the step counter and the envs agree, so
that what is saved there can be resumed. A second Ctrl-C or SIGTERM stops at once (then only the model is saved).
:class:`AtomicCheckpointCallback` saves at that same point: at the first rollout start (or the end of training) at
or after every ``save_freq`` steps.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

from stable_baselines3.common.callbacks import BaseCallback

__all__ = [
    "AtomicCheckpointCallback",
    "InterruptGuard",
    "SaveBestModel",
    "TrainingTerminated",
    "atomic_save",
    "atomic_write",
    "sigterm_as_interrupt",
]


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


def atomic_write(path: str | Path, write: Callable[[IO[bytes]], None]) -> Path:
    """Write ``path`` through a temporary file in its folder, flushed to disk, and a rename.

    :param path: the target file.
    :param write: writes the content to the binary file object it is given.
    :return: the path written.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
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


def _stop_exception(signum: int, how: str) -> BaseException:
    if signum == signal.SIGINT:
        return KeyboardInterrupt(f"Ctrl-C ({how})")
    return TrainingTerminated(f"signal {signum} (SIGTERM, {how})")


class InterruptGuard:
    """Ctrl-C and SIGTERM handling of a training run (module docstring), as a context manager.

    Outside ``learn`` (and in a thread other than the main one, where no handler can be installed) a signal stops
    at once: SIGINT raises ``KeyboardInterrupt`` as Python does, SIGTERM :class:`TrainingTerminated`. Between the
    ``on_training_start`` and ``on_training_end`` of :meth:`callback` the first signal is deferred to the next
    rollout start; :attr:`stopped_cleanly` then tells the handler of the exception that the state is consistent.
    """

    def __init__(self) -> None:
        self.requested: int | None = None
        self.deferring = False
        self.stopped_cleanly = False
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> InterruptGuard:
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM):
                self._previous[signum] = signal.signal(signum, self._handler)
        return self

    def __exit__(self, *exc: object) -> None:
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)
        self._previous.clear()

    def _handler(self, signum: int, frame: Any) -> None:
        if self.deferring and self.requested is None:
            self.requested = signum
            # os.write, not print: a handler that prints while the main thread prints raises "reentrant call".
            os.write(2, b"\nstopping at the end of this rollout so that the run can be resumed; "
                        b"Ctrl-C again stops at once\n")
            return
        raise _stop_exception(signum, "stopped at once")

    def stop_if_requested(self) -> None:
        """Raise the deferred stop, if one was asked for (called at a rollout start)."""
        if self.requested is not None:
            self.deferring = False
            self.stopped_cleanly = True
            raise _stop_exception(self.requested, "stopped at a rollout start")

    def callback(self) -> BaseCallback:
        """:return: the callback that defers signals during ``learn``; put it last in the callback list, so that a
        checkpoint due at the same rollout start is written first."""
        return _StopAtRolloutStart(self)


class _StopAtRolloutStart(BaseCallback):
    def __init__(self, guard: InterruptGuard) -> None:
        super().__init__(0)
        self.guard = guard

    def _on_training_start(self) -> None:
        self.guard.deferring = True

    def _on_rollout_start(self) -> None:
        self.guard.stop_if_requested()

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        # A stop asked for during the last rollout: training is complete, the run ends as a finished one.
        self.guard.deferring = False


class AtomicCheckpointCallback(BaseCallback):
    """SB3's ``CheckpointCallback`` (``<prefix>_<steps>_steps.zip`` every ``save_freq`` calls), saved atomically.

    A checkpoint falls due every ``save_freq`` calls and is written at the next rollout start (or at the end of
    training): SB3 calls ``on_step`` after the env step but before it stores the transition and trains, so a model
    saved there would not match its step counter; at the rollout start everything up to ``num_timesteps`` is
    stored and trained on. With the default ``train_freq`` (steps) that is at most ``train_freq`` steps later and
    ``<steps>`` is the step counter at the save.

    :param save_freq: save every this many calls (vector-env steps).
    :param save_path: the folder.
    :param name_prefix: file name prefix.
    :param verbose: 1 prints each save.
    :param on_save: called with the model and the path after each save (the recipe writes the resume bundle).
    """

    def __init__(
        self,
        save_freq: int,
        save_path: str | Path,
        name_prefix: str = "rl_model",
        verbose: int = 0,
        on_save: Callable[[Any, Path], Any] | None = None,
    ) -> None:
        super().__init__(verbose)
        self.save_freq = int(save_freq)
        self.save_path = Path(save_path)
        self.name_prefix = name_prefix
        self.on_save = on_save
        self._due = False

    def _init_callback(self) -> None:
        self.save_path.mkdir(parents=True, exist_ok=True)

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0:
            self._due = True
        return True

    def _on_rollout_start(self) -> None:
        self._save_if_due()

    def _on_training_end(self) -> None:
        self._save_if_due()

    def _save_if_due(self) -> None:
        if not self._due:
            return
        self._due = False
        path = atomic_save(self.model, self.save_path / f"{self.name_prefix}_{self.num_timesteps}_steps.zip")
        if self.on_save is not None:
            self.on_save(self.model, path)
        if self.verbose:
            print(f"Saving model checkpoint to {path}")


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
