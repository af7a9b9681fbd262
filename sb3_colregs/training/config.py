"""The configuration of one training run: every option of ``python -m sb3_colregs.train`` as a typed field.

A :class:`TrainConfig` is validated when it is built, so a run that starts has options that fit together and a
hyperparameter file that has an entry for its env; what can only be checked by building things (the preset, the
env, the model) is checked by :func:`sb3_colregs.training.train` before it trains anything.

A resumed run (``resume``, :mod:`sb3_colregs.training.resume`) is the same configuration with a few fields that may
change, :data:`RESUME_FREE_FIELDS` (the budget, logging, saving, the device); every other field must equal the
resumed run's, because the checkpoint and its replay buffer were made with it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym

import sb3_colregs  # registers the Colregs* envs the registry check looks for
from sb3_colregs.envs.perturbation import NOISE_KINDS
from sb3_colregs.training.hyperparams import default_hyperparams_path, load_hyperparams

__all__ = ["ALGOS", "CURRICULUM_ENVS", "DEMO_CONTROLLERS", "ENCODERS", "RESUME_FREE_FIELDS", "VEC_ENVS", "TrainConfig",
           "TrainConfigError"]

ALGOS = ("tesac", "sac")
ENCODERS = ("transformer", "lstm", "gru", "mlp", "nognn")
VEC_ENVS = ("auto", "dummy", "subproc")
#: Demonstrators of ``demo_episodes``: the D* Lite route follower and the classical controllers of
#: ``sb3_colregs.control.load_controller`` (spelled out here so that validating a config does not import the
#: controllers; ``tests/test_demonstrations_parallel.py`` checks the list against the factory's).
DEMO_CONTROLLERS = ("route", "colregs", "orca", "dwa")
#: The curriculum switches the scenario of a ColregsNav env, so it needs an env id that accepts every scenario.
CURRICULUM_ENVS = ("ColregsStatic-v0", "ColregsNav-v0")

#: Values of ``bc_labels``.
BC_LABELS = ("executed", "clean")
_INT_FIELDS = ("seed", "eval_freq", "eval_episodes", "save_freq", "curriculum_start", "demo_episodes", "dagger_rounds",
               "dagger_episodes",
               "critic_warmup", "bc_steps", "threads", "verbose")
_OPTIONAL_INT_FIELDS = ("n_timesteps", "n_envs", "learning_starts", "buffer_size")
_BOOL_FIELDS = ("curriculum", "prioritized_replay", "progress", "save_replay_buffer")
#: Fields a resumed run may set differently from the run it continues: the total budget, how the envs run, where and
#: how often it logs, evaluates and saves, the device. The model's hyperparameters come from the checkpoint
#: (``hyperparams`` only resolves the budget's default), ``load`` belongs to the start of the first run.
RESUME_FREE_FIELDS = ("n_timesteps", "vec_env", "log_folder", "hyperparams", "eval_freq", "eval_episodes",
                      "save_freq", "save_replay_buffer", "device", "threads", "progress", "verbose", "load", "resume")
# The rule "no PER for plain SAC" is about prioritized_replay=False, which the CLI spells --no-per.
_LIBRARY_NAMES = {"no_per": "TrainConfig.prioritized_replay=False"}


class TrainConfigError(ValueError):
    """A :class:`TrainConfig` rule that does not hold.

    The message is a template whose placeholders are option names, so that each rule is written once and read in
    the caller's vocabulary: ``str(error)`` names the fields (``TrainConfig.n_timesteps must be >= 1, got 0``),
    :meth:`render` with the CLI's flag names gives the CLI's message (``--n-timesteps must be >= 1, got 0``).

    :param field: the field the rule is about.
    :param template: ``str.format`` template; its placeholders are field names (``no_per`` for
        ``prioritized_replay=False``) and the keys of ``values``.
    :param values: values formatted into the message.
    """

    def __init__(self, field: str, template: str, **values: Any) -> None:
        self.field = field
        self.template = template
        self.values = values
        super().__init__(self.render())

    def render(self, names: Mapping[str, str] | None = None) -> str:
        """The message with option names from ``names`` (unlisted ones as ``TrainConfig.<field>``).

        :param names: option name for each field, e.g. ``{"n_timesteps": "--n-timesteps"}``.
        """
        return self.template.format_map(_Names(names or {}, self.values))


class _Names(dict):
    """``format_map`` mapping: a formatted value, else the caller's name of an option, else the field's name."""

    def __init__(self, names: Mapping[str, str], values: Mapping[str, Any]) -> None:
        super().__init__(values)
        self._names = names

    def __missing__(self, key: str) -> str:
        return self._names.get(key) or _LIBRARY_NAMES.get(key, f"TrainConfig.{key}")


@dataclass(frozen=True)
class TrainConfig:
    """Options of one training run (the flags of ``python -m sb3_colregs.train``, same defaults).

    :param algo: ``"tesac"`` (GAT+Transformer SAC with PER) or ``"sac"`` (MLP on the flattened observation).
    :param env_id: registered env id (``--env``).
    :param preset: TE-SAC preset (``"cpu"``, ``"paper"``); None uses the hyperparameter file's.
    :param encoder: temporal encoder ablation, one of :data:`ENCODERS` (TE-SAC only); None keeps the preset's.
    :param seed: training seed (env ``i`` is seeded ``seed + i``).
    :param n_timesteps: training steps; None uses the hyperparameter file's.
    :param n_envs: parallel envs; None uses the hyperparameter file's, else 1.
    :param vec_env: ``"auto"`` (subprocesses for more than one env), ``"dummy"`` or ``"subproc"``.
    :param log_folder: runs are written to ``<log_folder>/<algo>/<env_id>_<n>/``.
    :param hyperparams: rl-zoo3-style YAML; None uses :func:`default_hyperparams_path`.
    :param eval_freq: evaluate every this many env steps (0 = never).
    :param eval_episodes: episodes per evaluation.
    :param save_freq: checkpoint every this many env steps (0 = never).
    :param curriculum: the paper's Table 4 curriculum (``env_id`` in :data:`CURRICULUM_ENVS`).
    :param curriculum_start: curriculum phase to start in (1 = static, 2 = dynamic, 3 = encounters), e.g. after
        ``load``.
    :param load: start from this checkpoint (a ``.zip`` of the same algorithm): its weights and hyperparameters, a
        new step counter and an empty replay buffer.
    :param demo_episodes: seed the replay buffer with this many noisy demonstration episodes (TE-SAC only; with
        several envs they are spread over the envs' buffer columns, :mod:`sb3_colregs.tesac.demonstrations`).
    :param demo_controller: the demonstrator, one of :data:`DEMO_CONTROLLERS`: ``"route"`` (default, the D* Lite
        route follower) or a classical controller, e.g. ``"colregs"`` (the rule-based COLREGs expert, which also
        gives way and stands on; an env step with it took 2.2 ms against the route follower's 0.8 ms on a
        short static route). Needs ``demo_episodes`` unless
        ``"route"``.
    :param bc_alpha: TD3+BC-style actor regulariser towards the demonstrations (needs ``demo_episodes``).
    :param critic_warmup: critic-only SAC steps on the demonstrations after ``bc_steps`` (needs ``demo_episodes``).
    :param bc_steps: behaviour-clone the demonstrations into the actor for this many steps before SAC (needs
        ``demo_episodes``).
    :param dagger_rounds: DAgger rounds after the cloning (:mod:`sb3_colregs.tesac.dagger`): the cloned actor
        drives, the demonstrator labels its states, the actor is cloned again on all labelled data for ``bc_steps``
        (needs ``bc_steps`` and a classical ``demo_controller``); 0 (default): none.
    :param dagger_episodes: episodes per DAgger round (0: ``demo_episodes``).
    :param dagger_beta: β of the first DAgger round (the probability that a step executes the demonstrator's
        action); round ``i`` uses β ** i.
    :param bc_labels: what the cloning fits on the demonstrations: ``"executed"`` (default: the actions stepped,
        with their exploration noise) or ``"clean"`` (the demonstrator's own actions, :mod:`sb3_colregs.tesac.dagger`
        labels its rounds this way in either case).
    :param bc_loss: the cloning loss: ``"nll"`` (default: the likelihood of the labels under the actor's squashed
        Gaussian) or ``"mse"`` (squared error of the deterministic action, the spread fitted with the mean held).
    :param prioritized_replay: False trains with uniform replay (the PER ablation, CLI ``--no-per``; TE-SAC only).
    :param learning_starts: override of the hyperparameter file's ``learning_starts``.
    :param buffer_size: override of the replay buffer size.
    :param device: torch device.
    :param threads: torch threads (0 = torch's default); 1 by default because on a 2-core machine shared with
        the env more threads are slower.
    :param env_kwargs: ``gymnasium.make`` kwargs (JSON-able: they are written to ``config.yml``).
    :param progress: show a rich progress bar.
    :param verbose: SB3 verbosity.
    :param save_replay_buffer: write a resume bundle next to every checkpoint, ``interrupted.zip`` and the final
        zip (:mod:`sb3_colregs.training.resume`): replay buffer with its priorities, demonstrations, curriculum
        state, random states, the envs' episode records.
    :param resume: continue the run of this checkpoint zip, resume bundle or run folder (its latest bundle):
        step counter, schedules, replay buffer, curriculum phase and env episodes go on where they were, and
        ``learn`` trains ``n_timesteps`` minus the steps done. Every field but :data:`RESUME_FREE_FIELDS` must
        equal the resumed run's (:func:`sb3_colregs.training.resume.resume_config` builds such a config).
    :param obs_noise: ε of the training envs' observation perturbation
        (:class:`~sb3_colregs.envs.perturbation.ObservationNoise`, observation units: 0.05 = 50 m, 0.5 m/s); 0 (the
        default): none. The evaluation envs are never perturbed.
    :param obs_noise_kind: ``"gaussian"``, ``"uniform"`` or ``"worst_case"`` (bounded sign steps: random signs, or
        the FGSM ones against ``obs_noise_model``).
    :param obs_noise_model: with ``"worst_case"``: a checkpoint zip whose critic the perturbation attacks
        (:func:`sb3_colregs.training.adversary.critic_gradient`, loaded in each env's own process): a fixed
        attacker, typically the checkpoint the run starts from (``load``); None: random signs.
    :raises TrainConfigError: (a ``ValueError``) naming the first field whose rule does not hold.
    """

    algo: str
    env_id: str = "ColregsStatic-v0"
    preset: str | None = None
    encoder: str | None = None
    seed: int = 0
    n_timesteps: int | None = None
    n_envs: int | None = None
    vec_env: str = "auto"
    log_folder: Path = Path("logs")
    hyperparams: Path | None = None
    eval_freq: int = 10_000
    eval_episodes: int = 20
    save_freq: int = 50_000
    curriculum: bool = False
    curriculum_start: int = 1
    load: Path | None = None
    demo_episodes: int = 0
    demo_controller: str = "route"
    bc_alpha: float | None = None
    critic_warmup: int = 0
    bc_steps: int = 0
    dagger_rounds: int = 0
    dagger_episodes: int = 0
    dagger_beta: float = 0.5
    bc_labels: str = "executed"
    bc_loss: str = "nll"
    prioritized_replay: bool = True
    learning_starts: int | None = None
    buffer_size: int | None = None
    device: str = "auto"
    threads: int = 1
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    progress: bool = False
    verbose: int = 1
    save_replay_buffer: bool = False
    resume: Path | None = None
    obs_noise: float = 0.0
    obs_noise_kind: str = "gaussian"
    obs_noise_model: Path | None = None

    def __post_init__(self) -> None:
        # Paths may come as strings; frozen, so normalise through object.__setattr__.
        for name in ("log_folder", "hyperparams", "load", "resume", "obs_noise_model"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, Path(value))
        self._check_types()
        self._check_rules()

    def to_dict(self) -> dict[str, Any]:
        """:return: the fields as JSON-able values (paths as strings); ``TrainConfig(**d)`` rebuilds the config."""
        return {name: (str(value) if isinstance(value, Path) else value)
                for name, value in ((f, getattr(self, f)) for f in self.__dataclass_fields__)}

    @property
    def hyperparams_path(self) -> Path:
        """The hyperparameter file this run reads (``hyperparams`` or the default for ``algo``)."""
        return self.hyperparams if self.hyperparams is not None else default_hyperparams_path(self.algo)

    def _check_types(self) -> None:
        from sb3_colregs.tesac.demonstrations import BC_LOSSES  # here: the config module stays free of torch

        for name, choices in (("algo", ALGOS), ("vec_env", VEC_ENVS), ("demo_controller", DEMO_CONTROLLERS),
                              ("bc_labels", BC_LABELS), ("bc_loss", BC_LOSSES)):
            if getattr(self, name) not in choices:
                raise TrainConfigError(name, f"{{{name}}} must be one of {{choices}}, got {{value!r}}",
                                       choices=choices, value=getattr(self, name))
        if self.encoder is not None and self.encoder not in ENCODERS:
            raise TrainConfigError("encoder", "{encoder} must be None or one of {choices}, got {value!r}",
                                   choices=ENCODERS, value=self.encoder)
        for name in ("env_id", "device"):
            if not isinstance(getattr(self, name), str):
                raise TrainConfigError(name, f"{{{name}}} must be a str, got {{value!r}}", value=getattr(self, name))
        if self.preset is not None and not isinstance(self.preset, str):
            raise TrainConfigError("preset", "{preset} must be None or a str, got {value!r}", value=self.preset)
        for name in _INT_FIELDS + _OPTIONAL_INT_FIELDS:
            value = getattr(self, name)
            if (value is not None or name in _INT_FIELDS) and not _is_int(value):
                raise TrainConfigError(name, f"{{{name}}} must be an int, got {{value!r}}", value=value)
        for name in _BOOL_FIELDS:
            if not isinstance(getattr(self, name), bool):
                raise TrainConfigError(name, f"{{{name}}} must be a bool, got {{value!r}}", value=getattr(self, name))
        if self.bc_alpha is not None and not _is_finite_number(self.bc_alpha):
            raise TrainConfigError("bc_alpha", "{bc_alpha} must be None or a finite number, got {value!r}",
                                   value=self.bc_alpha)
        if not isinstance(self.env_kwargs, Mapping):
            raise TrainConfigError("env_kwargs", "{env_kwargs} must be a JSON object")
        object.__setattr__(self, "env_kwargs", dict(self.env_kwargs))
        try:
            json.dumps(self.env_kwargs)
        except (TypeError, ValueError) as exc:
            raise TrainConfigError("env_kwargs", "{env_kwargs} must be JSON-able (it is written to config.yml): "
                                   "{error}", error=exc) from exc

    def _check_rules(self) -> None:
        """The rules of the CLI's argument checks, in the same order."""
        known = sorted(e for e, spec in gym.registry.items() if spec.entry_point == sb3_colregs.ENV_ENTRY_POINT)
        if self.env_id not in gym.registry:
            raise TrainConfigError("env_id", "{env_id} {value!r} is not registered; sb3_colregs provides {known}",
                                   value=self.env_id, known=known)
        if self.env_id not in known:  # e.g. CartPole-v1: the extractor and the recipe need the ColregsNav spaces
            raise TrainConfigError("env_id", "{env_id} {value!r} is not a ColregsNav env; sb3_colregs provides "
                                   "{known}", value=self.env_id, known=known)
        for name in _OPTIONAL_INT_FIELDS:
            low = 0 if name == "learning_starts" else 1
            value = getattr(self, name)
            if value is not None and value < low:
                raise TrainConfigError(name, f"{{{name}}} must be >= {{low}}, got {{value}}", low=low, value=value)
        for name in ("eval_freq", "save_freq", "threads"):
            if getattr(self, name) < 0:
                raise TrainConfigError(name, f"{{{name}}} must be >= 0")
        if self.eval_episodes < 1:
            raise TrainConfigError("eval_episodes", "{eval_episodes} must be >= 1")
        if self.algo == "sac" and (self.preset or self.encoder or not self.prioritized_replay or self.demo_episodes):
            raise TrainConfigError("algo", "{preset}, {encoder}, {no_per} and {demo_episodes} apply to {algo} tesac "
                                   "only")
        if self.demo_episodes < 0:
            raise TrainConfigError("demo_episodes", "{demo_episodes} must be >= 0")
        if not (_is_finite_number(self.obs_noise) and self.obs_noise >= 0):
            raise TrainConfigError("obs_noise", "{obs_noise} must be a finite number >= 0, got {value!r}",
                                   value=self.obs_noise)
        if self.obs_noise_kind not in NOISE_KINDS:
            raise TrainConfigError("obs_noise_kind", "{obs_noise_kind} must be one of {kinds}, got {value!r}",
                                   kinds=list(NOISE_KINDS), value=self.obs_noise_kind)
        if self.obs_noise_model is not None:
            if self.obs_noise_kind != "worst_case" or not self.obs_noise > 0:
                raise TrainConfigError("obs_noise_model", "{obs_noise_model} needs {obs_noise_kind} worst_case and "
                                       "{obs_noise} > 0")
            if not self.obs_noise_model.is_file():
                raise TrainConfigError("obs_noise_model", "{obs_noise_model}: file {path} does not exist",
                                       path=self.obs_noise_model)
        if self.demo_controller != "route" and not self.demo_episodes:
            raise TrainConfigError("demo_controller", "{demo_controller} {value!r} needs {demo_episodes}",
                                   value=self.demo_controller)
        if self.bc_steps < 0 or (self.bc_steps and not self.demo_episodes):
            raise TrainConfigError("bc_steps", "{bc_steps} must be >= 0 and needs {demo_episodes}")
        if self.bc_alpha is not None and (self.bc_alpha <= 0 or not self.demo_episodes):
            raise TrainConfigError("bc_alpha", "{bc_alpha} must be > 0 and needs {demo_episodes}")
        if self.critic_warmup < 0 or (self.critic_warmup and not self.demo_episodes):
            raise TrainConfigError("critic_warmup", "{critic_warmup} must be >= 0 and needs {demo_episodes}")
        if self.dagger_rounds < 0 or (self.dagger_rounds and not self.bc_steps):
            raise TrainConfigError("dagger_rounds", "{dagger_rounds} must be >= 0 and needs {bc_steps}")
        if self.dagger_rounds and self.demo_controller == "route":
            raise TrainConfigError("dagger_rounds", "{dagger_rounds} needs a classical {demo_controller} (the route "
                                   "follower labels only the route, not the states the actor drifts to), got 'route'")
        if self.dagger_episodes < 0:
            raise TrainConfigError("dagger_episodes", "{dagger_episodes} must be >= 0 (0: {demo_episodes})")
        if not (_is_finite_number(self.dagger_beta) and 0.0 <= self.dagger_beta < 1.0):
            raise TrainConfigError("dagger_beta", "{dagger_beta} must be a number in [0, 1), got {value!r}",
                                   value=self.dagger_beta)
        if self.curriculum and self.env_id not in CURRICULUM_ENVS:
            raise TrainConfigError("curriculum", "{curriculum} switches scenarios of ColregsNav: use {env_id} "
                                   "ColregsStatic-v0 (or ColregsNav-v0)")
        if self.curriculum_start != 1 and not self.curriculum:
            raise TrainConfigError("curriculum_start", "{curriculum_start} needs {curriculum}")
        if self.curriculum:
            # Imported here: the phase table lives with the callback, which imports SB3 and torch.
            from sb3_colregs.tesac.callbacks import PAPER_PHASES

            if not 1 <= self.curriculum_start <= len(PAPER_PHASES):
                raise TrainConfigError("curriculum_start", "{curriculum_start} must be in 1..{n}, got {value}",
                                       n=len(PAPER_PHASES), value=self.curriculum_start)
        if self.load is not None and not self.load.is_file():
            raise TrainConfigError("load", "{load}: file {path} does not exist", path=self.load)
        if self.resume is not None and not self.resume.exists():
            raise TrainConfigError("resume", "{resume}: {path} does not exist (a checkpoint zip, its .resume bundle "
                                   "or a run folder)", path=self.resume)
        if self.resume is not None and self.load is not None:
            raise TrainConfigError("resume", "{resume} and {load} exclude each other: {load} starts a new run from a "
                                   "checkpoint's weights, {resume} continues the run that saved it")
        try:
            load_hyperparams(self.hyperparams_path, self.env_id)
        except ValueError as exc:
            raise TrainConfigError("hyperparams", "{hyperparams}: {error}", error=exc) from exc


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_finite_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
