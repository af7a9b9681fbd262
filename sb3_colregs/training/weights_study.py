"""One trial of the reward-weight study: train TE-SAC with weights α, β, γ, evaluate, score with J = S · C − U.

The weights are those of :class:`~sb3_colregs.envs.reward.RewardConfig` (safety, compliance, efficiency; Chen et
al. 2025, Sec. 3.4.1). The reward depends on the weights, so it cannot rank trials; the objective is
weight-independent and is computed from the held-out evaluation episodes (:func:`aggregate_episodes`):

* S — success rate: episodes that reached the goal;
* U — unsafe rate: episodes that ended in a collision with a vessel or on land;
* C — COLREGs compliance rate, the project's one definition
  (:func:`~sb3_colregs.envs.metrics.pooled_compliance_rate`): compliant encounters / encounters with a role,
  pooled over all episodes; 1 when there was no encounter (no rule could be broken).

The study around the trials (Optuna storage, samplers, resumption, result files) is
:mod:`sb3_colregs.training.optuna_study`; its command line is ``python -m sb3_colregs.tune``.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym

import sb3_colregs  # noqa: F401  (registers the Colregs* envs the registry check looks for)
from sb3_colregs.envs.metrics import pooled_compliance_rate
from sb3_colregs.envs.reward import RewardConfig
from sb3_colregs.training.errors import SetupError
from sb3_colregs.training.hyperparams import ResolvedModel, resolve_model_kwargs
from sb3_colregs.training.vec_env import EVAL_SEED_OFFSET, build_vec_env

__all__ = [
    "DEFAULT_GRID",
    "EVAL_SEED_OFFSET",
    "OBJECTIVE_FORMULA",
    "SEARCH_RANGES",
    "WEIGHTS",
    "TuneConfig",
    "aggregate_episodes",
    "check_buildable",
    "grid_values",
    "make_objective",
    "objective_value",
    "train_and_evaluate",
]

WEIGHTS = ("alpha", "beta", "gamma")
#: Grid of the ``grid`` sampler (the paper's grid is not published; this one brackets its choice 1.5/1.0/0.3).
DEFAULT_GRID: dict[str, tuple[float, ...]] = {"alpha": (1.0, 1.5, 2.0), "beta": (0.5, 1.0), "gamma": (0.1, 0.3, 0.5)}
#: Ranges of the ``tpe`` sampler (and the distributions every trial records, grid trials included).
SEARCH_RANGES: dict[str, tuple[float, float]] = {"alpha": (0.5, 3.0), "beta": (0.25, 2.0), "gamma": (0.05, 1.0)}
OBJECTIVE_FORMULA = "success_rate * compliance_term - unsafe_rate"


def aggregate_episodes(episodes: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Pool per-episode ``info["episode_metrics"]`` dicts into the components of the objective.

    :param episodes: episode metrics (keys ``success``, ``collision``, ``grounding``, ``timeout``,
        ``n_encounters`` and ``compliance`` with its ``n_compliant``).
    :return: ``success_rate``, ``collision_rate``, ``grounding_rate``, ``timeout_rate``, ``unsafe_rate``
        (collision or grounding), ``compliance_rate`` (pooled over the encounters of all episodes; None without
        any), ``compliance_term`` (the value used in J), ``n_episodes``, ``n_episodes_with_encounters`` and
        ``n_encounters``.
    :raises ValueError: for an empty list.
    """
    if not episodes:
        raise ValueError("aggregate_episodes needs at least one episode")
    n = len(episodes)

    def rate(pred: Any) -> float:
        return sum(1 for ep in episodes if pred(ep)) / n

    compliance = pooled_compliance_rate(episodes)
    encounters = [int(ep.get("n_encounters") or 0) for ep in episodes]
    return {
        "success_rate": rate(lambda ep: bool(ep["success"])),
        "collision_rate": rate(lambda ep: bool(ep["collision"])),
        "grounding_rate": rate(lambda ep: bool(ep["grounding"])),
        "timeout_rate": rate(lambda ep: bool(ep["timeout"])),
        "unsafe_rate": rate(lambda ep: bool(ep["collision"]) or bool(ep["grounding"])),
        "compliance_rate": compliance,
        "compliance_term": 1.0 if compliance is None else compliance,
        "n_episodes": n,
        "n_episodes_with_encounters": sum(1 for k in encounters if k > 0),
        "n_encounters": sum(encounters),
    }


def objective_value(metrics: dict[str, Any]) -> float:
    """The weight-independent objective ``J = success_rate · compliance_term − unsafe_rate`` (module docstring).

    :param metrics: a dict with ``success_rate``, ``compliance_term`` and ``unsafe_rate`` (as returned by
        :func:`aggregate_episodes` or stored in a trial's user attrs).
    :return: J in [−1, 1].
    """
    return float(metrics["success_rate"]) * float(metrics["compliance_term"]) - float(metrics["unsafe_rate"])


def grid_values(name: str, values: Sequence[float] | None) -> tuple[float, ...]:
    """The grid of one weight: ``values``, or :data:`DEFAULT_GRID`'s.

    :param name: ``"alpha"``, ``"beta"`` or ``"gamma"``.
    :param values: the grid values (None: the default grid).
    :return: the values as floats.
    :raises ValueError: unless they are distinct and inside :data:`SEARCH_RANGES` (every trial records that
        distribution, so a point outside it could not be stored).
    """
    vals = tuple(float(v) for v in (values if values is not None else DEFAULT_GRID[name]))
    lo, hi = SEARCH_RANGES[name]
    if not vals or len(set(vals)) != len(vals) or not all(lo <= v <= hi for v in vals):
        raise ValueError(f"grid values of {name} must be distinct values in [{lo}, {hi}], got {list(vals)}")
    return vals


@dataclass(frozen=True)
class TuneConfig:
    """What a study trains and evaluates; stored in the study and compared on resume.

    :param env_id: registered env id.
    :param seeds: training seeds (each trial trains one model per seed), distinct, in [0, EVAL_SEED_OFFSET − 1000).
    :param n_timesteps: training steps per seed.
    :param eval_episodes: evaluation episodes per seed.
    :param preset: TE-SAC preset of :mod:`sb3_colregs.nn.presets`.
    :param env_kwargs: extra ``gymnasium.make`` kwargs (JSON-able; not ``reward``, which the trial sets).
    :param hyperparams: the YAML entry of ``hyperparams/tesac.yml`` (or ``--hyperparams``) for the env.
    :param learning_starts: override of the YAML's ``learning_starts`` (None keeps it).
    :param buffer_size: override of the replay buffer size (None keeps it).
    :param n_envs: parallel training envs (None: the YAML's, or 1).
    """

    env_id: str
    seeds: tuple[int, ...]
    n_timesteps: int
    eval_episodes: int
    preset: str = "cpu"
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    hyperparams: dict[str, Any] = field(default_factory=dict)
    learning_starts: int | None = None
    buffer_size: int | None = None
    n_envs: int | None = None

    def __post_init__(self) -> None:
        from sb3_colregs.nn.presets import get_preset

        if self.env_id not in gym.registry:
            known = sorted(e for e in gym.registry if e.startswith("Colregs"))
            raise ValueError(f"TuneConfig.env_id {self.env_id!r} is not registered; sb3_colregs provides {known}")
        if not self.seeds:
            raise ValueError("TuneConfig.seeds must hold at least one seed")
        if len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"TuneConfig.seeds must be distinct, got {list(self.seeds)}")
        for s in self.seeds:
            if not (isinstance(s, int) and 0 <= s < EVAL_SEED_OFFSET - 1000):
                raise ValueError(f"TuneConfig.seeds must be ints in [0, {EVAL_SEED_OFFSET - 1000}), got {s!r}")
        for name, low in (("n_timesteps", 1), ("eval_episodes", 1)):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= low):
                raise ValueError(f"TuneConfig.{name} must be an int >= {low}, got {value!r}")
        for name, low in (("learning_starts", 0), ("buffer_size", 1), ("n_envs", 1)):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, int) and value >= low):
                raise ValueError(f"TuneConfig.{name} must be None or an int >= {low}, got {value!r}")
        get_preset(self.preset)
        if not isinstance(self.env_kwargs, dict):
            raise ValueError("TuneConfig.env_kwargs must be a dict")
        if "reward" in self.env_kwargs:
            raise ValueError("TuneConfig.env_kwargs must not set 'reward': each trial sets the reward weights")
        try:
            json.dumps(self.env_kwargs)
        except TypeError as exc:
            raise ValueError(f"TuneConfig.env_kwargs must be JSON-able (it is stored in the study): {exc}") from exc

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form (stored as the study's ``config`` user attr)."""
        out = asdict(self)
        out["seeds"] = list(self.seeds)
        return json.loads(json.dumps(out))

    def resolve_model(self) -> ResolvedModel:
        """The TE-SAC model of every trial, resolved as :func:`sb3_colregs.training.train` resolves its model."""
        return resolve_model_kwargs("tesac", self.hyperparams, preset=self.preset,
                                    n_timesteps=self.n_timesteps, n_envs=self.n_envs,
                                    learning_starts=self.learning_starts, buffer_size=self.buffer_size,
                                    hyperparams_path="TuneConfig.hyperparams")


def train_and_evaluate(
    cfg: TuneConfig, weights: dict[str, float], seed: int, save_path: Path | None = None, device: str = "auto"
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Train TE-SAC with the reward weights on one seed and evaluate it on held-out episodes.

    :param cfg: the study configuration.
    :param weights: ``{"alpha": α, "beta": β, "gamma": γ}``.
    :param seed: training seed (the evaluation env is seeded ``EVAL_SEED_OFFSET + seed``; its scenarios come
        from another random stream than the training episodes). It uses the paper's default reward weights, so
        the summary's ``eval_mean_reward`` is one scale across trials.
    :param save_path: where to save the trained model (None: not saved).
    :param device: torch device.
    :return: ``(summary, episodes)``: the summary has the :func:`aggregate_episodes` components of this seed,
        ``eval_mean_reward``, ``train_time_s`` and ``model``; ``episodes`` the per-episode metrics.
    """
    from sb3_colregs.tesac import TESAC
    from sb3_colregs.tesac.callbacks import evaluate_episodes

    resolved = cfg.resolve_model()
    train_kwargs = {**cfg.env_kwargs, "reward": weighted_reward(cfg.env_kwargs.get("reward"), weights)}
    venv = build_vec_env(cfg.env_id, resolved.n_envs, seed, train_kwargs, None, False)
    eval_env = build_vec_env(cfg.env_id, 1, EVAL_SEED_OFFSET + seed, dict(cfg.env_kwargs), None, False, "dummy")
    try:
        model = TESAC(resolved.policy, venv, seed=seed, device=device, verbose=0, **resolved.model_kwargs)
        start = time.perf_counter()
        model.learn(cfg.n_timesteps)
        train_time = time.perf_counter() - start
        rates, episodes = evaluate_episodes(model, eval_env, cfg.eval_episodes)
        if save_path is not None:
            save_path.parent.mkdir(parents=True, exist_ok=True)
            model.save(save_path)
    finally:
        venv.close()
        eval_env.close()
    summary = {"seed": seed, **aggregate_episodes(episodes), "eval_mean_reward": rates["mean_reward"],
               "train_time_s": train_time, "model": str(save_path) if save_path is not None else None}
    return summary, episodes


def weighted_reward(base: RewardConfig | Mapping[str, Any] | None, weights: Mapping[str, float]) -> RewardConfig:
    """The env's reward settings (``env_kwargs["reward"]``: a RewardConfig, a dict of its fields or None for the
    defaults) with the trial's α, β, γ: the other settings (e.g. ``compliance="rules"``) stay the user's.

    :param base: the reward settings of ``env_kwargs``.
    :param weights: ``{"alpha": α, "beta": β, "gamma": γ}``.
    :return: the reward of the trial.
    """
    if base is None:
        return RewardConfig(**weights)
    if isinstance(base, RewardConfig):
        return dataclasses.replace(base, **weights)
    return RewardConfig(**{**dict(base), **weights})


def check_buildable(cfg: TuneConfig) -> None:
    """One env reset and one model construction (tiny buffer), so bad options fail before any training.

    :param cfg: the study configuration.
    :raises SetupError: when the env or the model cannot be built.
    """
    from sb3_colregs.tesac import TESAC

    try:
        venv = build_vec_env(cfg.env_id, 1, 0, {**cfg.env_kwargs, "reward": RewardConfig()}, None, False, "dummy")
    except Exception as exc:
        raise SetupError(f"could not create {cfg.env_id} with {cfg.env_kwargs}: {exc}") from exc
    try:
        resolved = cfg.resolve_model()
        kwargs = dict(resolved.model_kwargs)
        kwargs["buffer_size"] = min(int(kwargs.get("buffer_size", 1_000_000)), 64)
        TESAC(resolved.policy, venv, device="cpu", **kwargs)
    except (TypeError, ValueError) as exc:
        raise SetupError(f"invalid TE-SAC hyperparameters: {exc}") from exc
    finally:
        venv.close()


def make_objective(cfg: TuneConfig, out: Path, device: str) -> Callable[[Any], float]:
    """The Optuna objective: J of the pooled evaluation episodes of every seed of ``cfg``.

    Every component, the per-seed summaries and ``duration_s`` are stored as trial user attrs. A trial that
    raises records ``error`` and ``traceback``; one interrupted by Ctrl-C records ``interrupted`` (so that the
    study can tell the two apart and re-queue only the second).

    :param cfg: the study configuration.
    :param out: results folder; trial ``n``'s models are saved as ``out/models/trial_<n>_seed_<s>.zip``.
    :param device: torch device.
    """
    import traceback

    def objective(trial: Any) -> float:
        weights = {name: trial.suggest_float(name, *SEARCH_RANGES[name]) for name in WEIGHTS}
        per_seed: list[dict[str, Any]] = []
        episodes: list[dict[str, Any]] = []
        start = time.perf_counter()
        try:
            for seed in cfg.seeds:
                path = out / "models" / f"trial_{trial.number:04d}_seed_{seed}.zip"
                summary, eps = train_and_evaluate(cfg, weights, seed, path, device)
                per_seed.append(summary)
                episodes.extend(eps)
        except Exception as exc:
            trial.set_user_attr("error", f"{type(exc).__name__}: {exc}")
            trial.set_user_attr("traceback", traceback.format_exc()[-4000:])
            raise
        except KeyboardInterrupt:
            trial.set_user_attr("interrupted", True)
            raise
        # Pooled over the episodes of all seeds (equal counts per seed, so S and U are also per-seed means).
        metrics = aggregate_episodes(episodes)
        for key, value in metrics.items():
            trial.set_user_attr(key, value)
        trial.set_user_attr("per_seed", per_seed)
        trial.set_user_attr("duration_s", time.perf_counter() - start)
        value = objective_value(metrics)
        trial.set_user_attr("objective", value)
        return value

    return objective
