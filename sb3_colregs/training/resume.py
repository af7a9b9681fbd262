"""Resume bundles: what a checkpoint zip leaves out, so that a resumed run is the run continued.

An SB3 zip holds the weights, the optimisers, the hyperparameters and the step counter, but not the replay buffer,
the random states or the envs. With ``TrainConfig.save_replay_buffer`` (``--save-replay-buffer``) the recipe writes
next to every checkpoint ``X.zip`` (the periodic ones, ``interrupted.zip`` and the final zip) a bundle ``X.resume``,
atomically (temporary file, fsync, ``os.replace``) and after the zip. It is an uncompressed zip archive of
``meta.json`` (readable without loading the rest) and ``state.pkl``:

* ``meta.json``: the checkpoint's file name and SHA-256 (a bundle never pairs with a zip it was not written for,
  e.g. after a stop between the two writes), the step counter, the run folder, the run's configuration
  (:meth:`TrainConfig.to_dict`, with the budget and the number of envs resolved) and the package versions;
* ``state.pkl``: the replay buffer object (for TE-SAC the
  :class:`~sb3_colregs.tesac.buffers.PrioritizedFrameReplayBuffer` with its frames, sum tree, levels, max/mean
  priority, β and its own generator), the demonstration buffer, the action noise, the random states (Python
  ``random``, numpy's global generator, torch's CPU and CUDA generators, the model's action space), for each VecEnv
  (training, evaluation, curriculum evaluation) the pending reset seeds and each env's
  :class:`~sb3_colregs.training.vec_env.EpisodeLog` record, and the callbacks' state (the curriculum's phase and
  history, the evaluation history and best mean reward).

Bundles are pickles: open only your own, as for SB3 zips. Consistency: checkpoints and bundles are written at a
rollout start (:class:`~sb3_colregs.training.safe_save.AtomicCheckpointCallback`), where every step counted has
been stored and trained on; a Ctrl-C or SIGTERM stops there too
(:class:`~sb3_colregs.training.safe_save.InterruptGuard`), so ``interrupted.zip`` gets a bundle, except after a
second signal or an error: the state is then mid-step and only the model is saved.

Resuming (``TrainConfig.resume``, ``--resume RUN_DIR_OR_ZIP``; :func:`find_resume_point` picks a run folder's
latest bundle) loads the zip without resetting the envs, puts the buffers back, replays each env's current
episode from its record (and checks that the replayed observation equals the one the model saved), restores the
callbacks and, last, the random states, then calls ``learn(n_timesteps - num_timesteps,
reset_num_timesteps=False)``: the step counter, the learning-rate and PER-β schedules (functions of
``num_timesteps / n_timesteps``), the entropy coefficient and its optimiser, the priorities and the curriculum
phase go on where they were, and callbacks fire at the same steps as in the first run. A run resumed from a
checkpoint ends with the same parameters as the same run without the stop (one torch thread;
``tests/test_training_resume.py``). The resumed run writes a new run folder whose ``config.yml`` and
``summary.json`` name the bundle it ``resumed_from``; ``progress.csv`` and the monitor CSVs start at the resume,
``evaluations.npz`` and ``curriculum.jsonl`` carry the inherited history.

Not restored, and why: a gSDE noise matrix drawn at a rollout start and an action noise's internal state (SB3's
``learn`` resets the noise; SAC here uses neither); timing fields (``time/fps``, monitor ``t``); ``best_model.zip``
of the first run (the resumed folder has a new one only once an evaluation beats the inherited best); a budget
changed at resume stretches the schedules (SB3 computes them from the new total).
"""

from __future__ import annotations

import copy
import hashlib
import json
import pickle
import random
import time
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import IO, Any

import numpy as np

from sb3_colregs.training.config import RESUME_FREE_FIELDS, TrainConfig
from sb3_colregs.training.errors import SetupError
from sb3_colregs.training.run_folder import versions

__all__ = [
    "BUNDLE_SUFFIX",
    "BundleWriter",
    "ResumePoint",
    "bundle_path",
    "config_differences",
    "config_record",
    "find_resume_point",
    "load_state",
    "restore_run_state",
    "resume_config",
]

#: File suffix of a resume bundle: ``checkpoints/tesac_50000_steps.zip`` -> ``checkpoints/tesac_50000_steps.resume``.
BUNDLE_SUFFIX = ".resume"
_FORMAT = "sb3_colregs.resume/1"
_META = "meta.json"
_STATE = "state.pkl"
#: Callback state restored from a bundle: SB3's EvalCallback attributes that its evaluations.npz and best model use.
_EVAL_ATTRS = ("best_mean_reward", "last_mean_reward", "evaluations_results", "evaluations_timesteps",
               "evaluations_length", "evaluations_successes")


def bundle_path(checkpoint: str | Path) -> Path:
    """:return: the resume bundle that belongs to a checkpoint zip (same folder and stem, :data:`BUNDLE_SUFFIX`)."""
    return Path(checkpoint).with_suffix(BUNDLE_SUFFIX)


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _json_normal(value: Any) -> Any:
    """The value as it reads back from JSON (paths as strings, tuples as lists), for comparisons."""
    return json.loads(json.dumps(value, default=str))


# ---------------------------------------------------------------------------------------------------- finding


@dataclass(frozen=True)
class ResumePoint:
    """A checkpoint zip and its verified resume bundle.

    :param bundle: the ``.resume`` file.
    :param checkpoint: the zip it belongs to.
    :param meta: the bundle's ``meta.json``.
    """

    bundle: Path
    checkpoint: Path
    meta: dict[str, Any]

    @property
    def num_timesteps(self) -> int:
        """:return: the step counter of the checkpoint."""
        return int(self.meta["num_timesteps"])

    @property
    def config(self) -> dict[str, Any]:
        """:return: the configuration of the run that wrote the bundle (:func:`config_record`)."""
        return dict(self.meta["config"])


def _read_meta(bundle: Path) -> dict[str, Any]:
    try:
        with zipfile.ZipFile(bundle) as zf:
            meta = json.loads(zf.read(_META))
    except (OSError, zipfile.BadZipFile, KeyError, ValueError) as exc:
        raise SetupError(f"{bundle}: not a readable resume bundle: {type(exc).__name__}: {exc}") from exc
    if not isinstance(meta, dict) or meta.get("format") != _FORMAT:
        raise SetupError(f"{bundle}: not a resume bundle of this version (format {meta.get('format')!r}, expected "
                         f"{_FORMAT!r})")
    return meta


def _verified(bundle: Path, meta: dict[str, Any]) -> ResumePoint:
    checkpoint = bundle.with_name(meta["checkpoint"])
    if not checkpoint.is_file():
        raise SetupError(f"{bundle}: its checkpoint {checkpoint.name} is missing")
    if _sha256(checkpoint) != meta["checkpoint_sha256"]:
        raise SetupError(f"{bundle} does not match {checkpoint}: the zip was written after the bundle (e.g. a stop "
                         "between the two saves or a later save over it); resume from another checkpoint")
    return ResumePoint(bundle=bundle, checkpoint=checkpoint, meta=meta)


def find_resume_point(path: str | Path) -> ResumePoint:
    """The resume point that ``path`` names.

    :param path: a checkpoint zip (its bundle is next to it), a ``.resume`` bundle, or a run folder: there the
        bundle with the largest step counter among ``*.resume`` and ``checkpoints/*.resume`` whose zip matches
        (the latest written among equals).
    :return: the :class:`ResumePoint`.
    :raises SetupError: no bundle, an unreadable one, or one whose zip is missing or was replaced.
    """
    path = Path(path)
    if not path.exists():
        raise SetupError(f"{path} does not exist (a checkpoint zip, its {BUNDLE_SUFFIX} bundle or a run folder)")
    if path.is_dir():
        bundles = sorted(path.glob(f"*{BUNDLE_SUFFIX}")) + sorted((path / "checkpoints").glob(f"*{BUNDLE_SUFFIX}"))
        if not bundles:
            raise SetupError(f"{path}: no resume bundle (*{BUNDLE_SUFFIX}) in the run folder or its checkpoints/: "
                             "the run was trained without --save-replay-buffer (TrainConfig.save_replay_buffer), "
                             "or it stopped mid-step and has only interrupted.zip (--load starts a new run from a "
                             "zip's weights)")
        problems: list[str] = []
        candidates: list[tuple[Path, dict[str, Any]]] = []
        for bundle in bundles:
            try:
                candidates.append((bundle, _read_meta(bundle)))
            except SetupError as exc:
                problems.append(str(exc))
        candidates.sort(key=lambda c: (int(c[1]["num_timesteps"]), float(c[1].get("written_unix", 0.0))),
                        reverse=True)
        for bundle, meta in candidates:
            try:
                return _verified(bundle, meta)
            except SetupError as exc:
                problems.append(str(exc))
        raise SetupError(f"{path}: no usable resume bundle: " + "; ".join(problems))
    bundle = path if path.suffix == BUNDLE_SUFFIX else bundle_path(path)
    if not bundle.is_file():
        raise SetupError(f"{path}: no resume bundle {bundle.name} next to it: the run was trained without "
                         "--save-replay-buffer (TrainConfig.save_replay_buffer), or it stopped mid-step and saved "
                         "only the model; --load starts a new run from the zip's weights")
    meta = _read_meta(bundle)
    if path.suffix != BUNDLE_SUFFIX and meta["checkpoint"] != path.name:
        raise SetupError(f"{bundle} was written for {meta['checkpoint']}, not {path.name}")
    return _verified(bundle, meta)


# ---------------------------------------------------------------------------------------------------- configs


def config_record(config: TrainConfig, n_timesteps: int, n_envs: int) -> dict[str, Any]:
    """The configuration a bundle records: ``config`` with the budget and the envs resolved, absolute paths (a
    resume may start elsewhere) and no ``load`` / ``resume`` (they belong to how this run started).

    :param config: the run's configuration.
    :param n_timesteps: the resolved budget.
    :param n_envs: the resolved number of envs.
    :return: :meth:`TrainConfig.to_dict` of it.
    """
    return replace(config, n_timesteps=n_timesteps, n_envs=n_envs, load=None, resume=None,
                   log_folder=config.log_folder.resolve(), hyperparams=config.hyperparams_path.resolve()).to_dict()


def config_differences(config: TrainConfig, recorded: dict[str, Any]) -> list[tuple[str, Any, Any]]:
    """The fields outside :data:`RESUME_FREE_FIELDS` in which ``config`` differs from a bundle's configuration.

    :param config: the configuration of the resumed run (``n_envs`` resolved).
    :param recorded: :attr:`ResumePoint.config`.
    :return: ``(field, value in config, recorded value)`` for each difference, in field order.
    """
    given = config.to_dict()
    # A field the bundle does not record is newer than the run, which therefore ran with its default.
    defaults = TrainConfig.__dataclass_fields__
    old = {name: recorded.get(name, defaults[name].default) for name in given}
    return [(name, given[name], old[name]) for name in given
            if name not in RESUME_FREE_FIELDS and _json_normal(given[name]) != _json_normal(old[name])]


def resume_config(path: str | Path, **overrides: Any) -> TrainConfig:
    """The configuration that continues the run of a resume point: its own, with ``overrides``.

    :param path: as :func:`find_resume_point`; the config's ``resume`` is the bundle found, so that a later
        checkpoint of the same folder does not change what it resumes.
    :param overrides: fields to change, among :data:`RESUME_FREE_FIELDS` (e.g. ``n_timesteps`` to extend the run).
    :return: the :class:`TrainConfig`.
    :raises SetupError: no usable bundle, or an override of a field that must stay as it was.
    """
    fixed = sorted(set(overrides) - set(RESUME_FREE_FIELDS))
    if fixed:
        raise SetupError(f"resume: {fixed} cannot change when a run is resumed (the checkpoint and its replay "
                         f"buffer were made with them); fields that may: {list(RESUME_FREE_FIELDS)}")
    point = find_resume_point(path)
    return TrainConfig(**{**point.config, **overrides, "resume": point.bundle})


# ---------------------------------------------------------------------------------------------------- writing


def _rng_states(model: Any) -> dict[str, Any]:
    import torch as th

    # The legacy global generator on purpose: it is the state SB3 and user code draw from (np.random.*).
    states: dict[str, Any] = {"python": random.getstate(), "numpy": np.random.get_state(),  # noqa: NPY002
                              "torch": th.get_rng_state(),
                              "action_space": model.action_space.np_random.bit_generator.state}
    if th.cuda.is_available() and th.cuda.is_initialized():
        states["cuda"] = th.cuda.get_rng_state_all()
    return states


def _vec_env_state(venv: Any) -> dict[str, Any]:
    return {"num_envs": venv.num_envs, "seeds": list(venv._seeds), "options": copy.deepcopy(venv._options),
            "envs": venv.env_method("resume_state")}


class BundleWriter:
    """Writes the resume bundle of a checkpoint (module docstring); the recipe calls :meth:`write` after each save.

    :param record: :func:`config_record` of the run.
    :param run_dir: the run folder.
    :param envs: the run's VecEnvs by role (``"train"``, ``"eval"``, ``"curriculum"``), built ``resumable``.
    :param callbacks: the callbacks whose state is kept (``"eval"``: an ``EvalCallback``, ``"curriculum"``: a
        :class:`~sb3_colregs.tesac.callbacks.CurriculumCallback`); filled in once they exist.
    :param resumed_from: the bundle this run was resumed from, recorded in the meta.
    """

    def __init__(self, record: dict[str, Any], run_dir: Path, envs: dict[str, Any], callbacks: dict[str, Any],
                 resumed_from: Path | None = None) -> None:
        self.record = record
        self.run_dir = Path(run_dir)
        self.envs = envs
        self.callbacks = callbacks
        self.resumed_from = resumed_from

    def state(self, model: Any) -> dict[str, Any]:
        """:return: the content of ``state.pkl`` for ``model`` now."""
        callbacks: dict[str, Any] = {}
        if "eval" in self.callbacks:
            cb = self.callbacks["eval"]
            callbacks["eval"] = {name: copy.deepcopy(getattr(cb, name)) for name in _EVAL_ATTRS}
        if "curriculum" in self.callbacks:
            callbacks["curriculum"] = copy.deepcopy(self.callbacks["curriculum"].state_dict())
        return {
            "replay_buffer": model.replay_buffer,
            "demo_buffer": getattr(model, "demo_buffer", None),
            "action_noise": model.action_noise,
            "rng": _rng_states(model),
            "envs": {role: _vec_env_state(venv) for role, venv in self.envs.items()},
            "callbacks": callbacks,
        }

    def write(self, model: Any, checkpoint: str | Path) -> Path:
        """Write ``<checkpoint stem>.resume`` for the zip just saved from ``model``.

        :param model: the model the zip was saved from, unchanged since.
        :param checkpoint: the zip.
        :return: the bundle's path.
        """
        checkpoint = Path(checkpoint)
        from sb3_colregs.training.safe_save import atomic_write

        state = self.state(model)
        buffer = model.replay_buffer
        curriculum = self.callbacks.get("curriculum")
        meta = {
            "format": _FORMAT,
            "checkpoint": checkpoint.name,
            "checkpoint_sha256": _sha256(checkpoint),
            "num_timesteps": int(model.num_timesteps),
            "episode_num": int(model._episode_num),
            "run_dir": str(self.run_dir.resolve()),
            "written_unix": time.time(),
            "config": self.record,
            "model_buffer_size": int(model.buffer_size),
            "replay_buffer": {"class": f"{type(buffer).__module__}.{type(buffer).__qualname__}",
                              "transitions": int(buffer.size()) * int(buffer.n_envs)},
            "demo_buffer": state["demo_buffer"] is not None,
            "curriculum_phase": None if curriculum is None else curriculum.phase.name,
            "resumed_from": None if self.resumed_from is None else str(self.resumed_from),
            "versions": versions(),
        }

        def write(fh: IO[bytes]) -> None:
            with zipfile.ZipFile(fh, "w", zipfile.ZIP_STORED, allowZip64=True) as zf:
                zf.writestr(_META, json.dumps(meta, indent=2))
                with zf.open(_STATE, "w", force_zip64=True) as member:
                    pickle.dump(state, member, protocol=pickle.HIGHEST_PROTOCOL)

        return atomic_write(bundle_path(checkpoint), write)


# ---------------------------------------------------------------------------------------------------- restoring


def load_state(point: ResumePoint) -> dict[str, Any]:
    """:return: the ``state.pkl`` of a resume point's bundle.

    :raises SetupError: the bundle cannot be read.
    """
    try:
        with zipfile.ZipFile(point.bundle) as zf, zf.open(_STATE) as fh:
            return pickle.load(fh)
    except Exception as exc:  # unpickling can fail in many ways (missing classes, truncation)
        raise SetupError(f"{point.bundle}: cannot read its state: {type(exc).__name__}: {exc}") from exc


def _same_obs(obs: Any, saved: Any, index: int) -> bool:
    if isinstance(saved, dict):
        return isinstance(obs, dict) and set(obs) == set(saved) and all(
            np.array_equal(np.asarray(obs[key]), saved[key][index]) for key in saved)
    return np.array_equal(np.asarray(obs), np.asarray(saved)[index])


def _restore_vec_env(role: str, venv: Any, saved: dict[str, Any], last_obs: Any = None) -> None:
    if saved["num_envs"] != venv.num_envs:
        raise SetupError(f"resume: the bundle's {role} VecEnv has {saved['num_envs']} envs, this run's "
                         f"{venv.num_envs}")
    for i, env_state in enumerate(saved["envs"]):
        obs, problem = venv.env_method("restore_resume_state", env_state, indices=[i])[0]
        if problem is None and last_obs is not None and not _same_obs(obs, last_obs, i):
            problem = "the replayed observation differs from the one the model saved"
        if problem is not None:
            raise SetupError(f"resume: {role} env {i} cannot be brought back to the checkpoint's state: {problem}")
    venv._seeds = list(saved["seeds"])
    venv._options = copy.deepcopy(saved["options"])


def restore_run_state(
    model: Any, state: dict[str, Any], point: ResumePoint, envs: dict[str, Any], callbacks: dict[str, Any],
    all_callbacks: list[Any],
) -> None:
    """Put a bundle's state into a run built for it: buffers, envs, callbacks and, last, the random states.

    Call it right before ``learn``: the random states are set last so that nothing built after them draws from
    the generators. The model must have been loaded from ``point.checkpoint`` with ``force_reset=False``.

    :param model: the loaded model.
    :param state: :func:`load_state` of ``point``.
    :param point: the resume point.
    :param envs: the new run's VecEnvs by role (as :class:`BundleWriter`).
    :param callbacks: the new run's stateful callbacks by role (as :class:`BundleWriter`).
    :param all_callbacks: every callback of the new run: their call counters are set to the steps done, so
        that periodic ones (checkpoints, evaluations, curriculum) fire at the same steps as in the first run.
    :raises SetupError: the state does not fit the run (step counter, envs, curriculum phases).
    """
    import torch as th

    if int(model.num_timesteps) != point.num_timesteps:
        raise SetupError(f"resume: {point.checkpoint} is at step {model.num_timesteps}, its bundle at "
                         f"{point.num_timesteps}")
    buffer = state["replay_buffer"]
    buffer.device = model.device
    model.replay_buffer = buffer
    model.buffer_size = int(point.meta["model_buffer_size"])
    if state["demo_buffer"] is not None:
        state["demo_buffer"].device = model.device
        model.demo_buffer = state["demo_buffer"]
    model.action_noise = state["action_noise"]
    for role, venv in envs.items():
        if role in state["envs"]:
            _restore_vec_env(role, venv, state["envs"][role], model._last_obs if role == "train" else None)
        elif role == "train":
            raise SetupError(f"resume: {point.bundle} has no training env state")
    saved_callbacks = state["callbacks"]
    if "curriculum" in callbacks:
        if "curriculum" not in saved_callbacks:
            raise SetupError(f"resume: {point.bundle} was written without a curriculum")
        try:
            callbacks["curriculum"].load_state_dict(saved_callbacks["curriculum"])
        except ValueError as exc:
            raise SetupError(f"resume: {exc}") from exc
    if "eval" in callbacks and "eval" in saved_callbacks:
        for name, value in saved_callbacks["eval"].items():
            setattr(callbacks["eval"], name, copy.deepcopy(value))
    n_calls = int(model.num_timesteps) // int(model.n_envs)
    for cb in all_callbacks:
        cb.n_calls = n_calls
    rng = state["rng"]
    random.setstate(rng["python"])
    np.random.set_state(rng["numpy"])  # noqa: NPY002 -- the global generator, see _rng_states
    th.set_rng_state(rng["torch"])
    if "cuda" in rng and th.cuda.is_available() and len(rng["cuda"]) == th.cuda.device_count():
        th.cuda.set_rng_state_all(rng["cuda"])
    model.action_space.np_random.bit_generator.state = rng["action_space"]
