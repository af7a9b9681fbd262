"""rl-zoo3 launcher: ``python -m sb3_colregs.zoo <rl_zoo3 train arguments>`` (optional ``[zoo]`` extra).

rl-zoo3 picks algorithms from the table ``rl_zoo3.utils.ALGOS`` (``--algo`` choices are read from it when
``rl_zoo3.train.train`` parses its arguments) and, for third-party algorithms, documents registering the class
in that table and then calling ``train()`` (its ``train_sbx.py`` does exactly this). This module registers
``"tesac"`` → :class:`sb3_colregs.tesac.TESAC` and runs rl-zoo3's train entry point, so every rl-zoo3 option
works (``--env``, ``-n``, ``--eval-freq``, ``-params``, ``--env-kwargs``, ``-f``, ``--seed``, ...)::

    python -m sb3_colregs.zoo --algo tesac --env ColregsStatic-v0 --gym-packages sb3_colregs \\
        --conf-file zoo_configs/tesac.py

Hyperparameters: rl-zoo3 YAML files cannot name our features extractor class (it only turns the *policy*
string into a class), so TE-SAC needs a Python config, a module or ``.py`` file whose ``hyperparams`` dict has
one entry per env id (``--conf-file zoo_configs/tesac.py`` or ``--conf-file zoo_configs.tesac``).
:func:`sb3_colregs.training.tesac_hyperparams` (re-exported here) builds those entries from the same sources as
``python -m sb3_colregs.train`` (``hyperparams/tesac.yml`` plus a preset of :mod:`sb3_colregs.nn.presets`), so
both CLIs train the same model. Without ``--conf-file`` this launcher uses the module ``sb3_colregs.zoo`` itself
(its lazy ``hyperparams`` attribute). The preset is ``cpu`` by default; ``--preset paper`` (a launcher option,
removed before rl-zoo3 parses the rest) or the environment variable ``SB3_COLREGS_ZOO_PRESET=paper`` switches it.

rl-zoo3's own hyperparameter search (``-optimize``) samples SAC parameters that replace ``policy_kwargs``
(and with it the TE-SAC extractor), so it is refused for ``tesac``; reward-weight studies are
``python -m sb3_colregs.tune``.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from typing import Any

import sb3_colregs  # noqa: F401  (registers the Colregs* envs, as --gym-packages sb3_colregs would)
from sb3_colregs.training.zoo_hyperparams import PRESET_ENV_VAR, tesac_hyperparams

__all__ = ["PRESET_ENV_VAR", "main", "register_tesac", "tesac_hyperparams"]

_OPTIMIZE_FLAGS = ("-optimize", "--optimize-hyperparameters")
_CONF_FLAGS = ("-conf", "--conf-file")


def _require_rl_zoo3() -> Any:
    try:
        import rl_zoo3
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise SystemExit("error: rl-zoo3 is not installed; install the extra: pip install 'sb3_colregs[zoo]'") from exc
    return rl_zoo3


def register_tesac() -> None:
    """Add ``"tesac"`` → :class:`TESAC` to rl-zoo3's algorithm table (idempotent).

    ``rl_zoo3.train`` and ``rl_zoo3.exp_manager`` import the same dict object from ``rl_zoo3.utils``; the
    module attributes are re-pointed too, as rl-zoo3's own SBX launcher does, in case a version copies it.
    (``rl_zoo3.enjoy`` shares the dict as well; it is not imported here because rl_zoo3 2.9.2's
    ``load_from_hub`` needs ``requests``, which rl_zoo3 does not declare.)
    """
    _require_rl_zoo3()
    import rl_zoo3.exp_manager
    import rl_zoo3.train
    import rl_zoo3.utils

    from sb3_colregs.tesac import TESAC

    algos = rl_zoo3.utils.ALGOS
    algos["tesac"] = TESAC
    for module in (rl_zoo3, rl_zoo3.train, rl_zoo3.exp_manager):
        module.ALGOS = algos


def __getattr__(name: str) -> Any:
    # Lazy so that importing the module (e.g. for ``register_tesac``) reads no file and builds no config.
    if name == "hyperparams":
        return tesac_hyperparams()
    raise AttributeError(f"module 'sb3_colregs.zoo' has no attribute {name!r}")


def _split_launcher_args(argv: Sequence[str]) -> tuple[str | None, list[str]]:
    """Take ``--preset NAME`` / ``--preset=NAME`` out of ``argv``; the rest goes to rl-zoo3."""
    preset: str | None = None
    rest: list[str] = []
    it = iter(argv)
    for arg in it:
        if arg == "--preset":
            preset = next(it, None)
            if preset is None:
                raise SystemExit("error: --preset needs a value (cpu or paper)")
        elif arg.startswith("--preset="):
            preset = arg.split("=", 1)[1]
        else:
            rest.append(arg)
    return preset, rest


def _algo_of(argv: Sequence[str]) -> str | None:
    for i, arg in enumerate(argv):
        if arg == "--algo" and i + 1 < len(argv):
            return argv[i + 1]
        if arg.startswith("--algo="):
            return arg.split("=", 1)[1]
    return None


def main(argv: Sequence[str] | None = None) -> None:
    """Register TE-SAC and run ``rl_zoo3.train.train()`` with ``argv`` (default ``sys.argv[1:]``).

    :param argv: rl-zoo3 train arguments, plus this launcher's optional ``--preset NAME``.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    preset, zoo_argv = _split_launcher_args(argv)
    algo = _algo_of(zoo_argv)
    if algo == "tesac" and any(a in _OPTIMIZE_FLAGS for a in zoo_argv):
        raise SystemExit("error: rl-zoo3's -optimize samples SAC policy_kwargs and would drop the TE-SAC extractor; "
                         "tune reward weights with `python -m sb3_colregs.tune` instead")
    if preset is not None:
        from sb3_colregs.nn.presets import get_preset

        try:
            get_preset(preset)
        except ValueError as exc:
            raise SystemExit(f"error: --preset: {exc}") from exc
        # Read by tesac_hyperparams() when the config is built, whichever --conf-file form is used.
        os.environ[PRESET_ENV_VAR] = preset
    if algo == "tesac" and not any(a in _CONF_FLAGS or a.startswith("--conf-file=") for a in zoo_argv):
        zoo_argv += ["--conf-file", "sb3_colregs.zoo"]
    register_tesac()
    from rl_zoo3.train import train

    saved = sys.argv
    sys.argv = ["python -m sb3_colregs.zoo", *zoo_argv]
    try:
        train()
    finally:
        sys.argv = saved


if __name__ == "__main__":
    main()
