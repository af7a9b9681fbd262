"""The error a training run or a weight study raises when it cannot be set up."""

from __future__ import annotations

__all__ = ["SetupError"]


class SetupError(ValueError):
    """Something needed before training could not be built: an env, the model, a checkpoint, a study's storage.

    Raised before any step is trained, so nothing is lost; the CLIs print it as ``error: <message>`` and exit.
    A ``ValueError`` because the cause is always an input (options, files, hyperparameters).
    """
