"""Reward-weight study CLI: ``python -m sb3_colregs.tune`` (Optuna; DESIGN.md "Optuna reproduces the reward-weight
grid search").

Each trial picks the weights α, β, γ of :class:`~sb3_colregs.envs.reward.RewardConfig` (safety, compliance,
efficiency; Chen et al. 2025, Sec. 3.4.1), trains TE-SAC for ``--n-timesteps`` steps on every ``--seeds`` seed
and evaluates each model on held-out episodes. The reward itself depends on the weights, so it cannot rank
trials; the objective is weight-independent (see :func:`objective_value`)::

    J = S · C − U

* S — success rate: evaluation episodes that reached the goal;
* U — unsafe rate: evaluation episodes that ended in a collision with a vessel or on land;
* C — COLREGs compliance rate: mean ``compliance_rate`` of the evaluation episodes that had at least one
  encounter with a role; 1 when none had one (no rule could be broken).

S and U are pooled over all evaluation episodes of all seeds (equal counts per seed, so also the mean of the
per-seed rates); J lies in [−1, 1]. Every component, the per-seed values and the saved model paths are stored as
trial user attributes.

Samplers: ``grid`` (default) is the paper's grid search. The paper does not give its grid; we use
:data:`DEFAULT_GRID` (α ∈ {1.0, 1.5, 2.0}, β ∈ {0.5, 1.0}, γ ∈ {0.1, 0.3, 0.5}: 18 points around its chosen
α = 1.5, β = 1.0, γ = 0.3), changeable with ``--grid-alpha/--grid-beta/--grid-gamma``. ``tpe`` samples the
continuous ranges :data:`SEARCH_RANGES` (which contain the grid, so one study may mix both).

Evaluation: training env ``i`` of seed ``s`` is seeded ``s + i``; the evaluation env ``EVAL_SEED_OFFSET + s``
(as ``python -m sb3_colregs.train`` does), so its scenarios come from a different random stream than the
training episodes. It uses the paper's default reward weights, which makes the stored ``eval_mean_reward`` one
scale across trials (informational; not part of J).

Bookkeeping: ``--storage`` is an Optuna RDB URL (``sqlite:///study.db``); ``--trials N`` is the number of
finished trials the study should have, so re-running the same command resumes it and runs only the missing
ones. The study stores its configuration and refuses to resume with a different one (env, seeds, budget,
preset, hyperparameters). A trial that raises is recorded as FAIL with its error (user attrs ``error``,
``traceback``) and counts as finished; the study goes on. A trial interrupted by Ctrl-C, or left RUNNING by a
killed process (detected by Optuna's heartbeat once it is older than :data:`GRACE_PERIOD_S`), is re-queued
with the same weights when the study is resumed. ``DIR/trials.csv``, ``DIR/best.json`` and a rich table are
written at the end of every invocation; models are kept in ``DIR/models/``.
"""

from __future__ import annotations

import argparse
import copy
import csv
import json
import math
import sys
import time
import traceback
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym

import sb3_colregs  # noqa: F401  (registers the envs)
from sb3_colregs.envs.reward import RewardConfig

__all__ = [
    "DEFAULT_GRID",
    "EVAL_SEED_OFFSET",
    "OBJECTIVE_FORMULA",
    "SEARCH_RANGES",
    "TuneConfig",
    "aggregate_episodes",
    "main",
    "objective_value",
    "train_and_evaluate",
]

WEIGHTS = ("alpha", "beta", "gamma")
#: Grid of the ``grid`` sampler (the paper's grid is not published; this one brackets its choice 1.5/1.0/0.3).
DEFAULT_GRID: dict[str, tuple[float, ...]] = {"alpha": (1.0, 1.5, 2.0), "beta": (0.5, 1.0), "gamma": (0.1, 0.3, 0.5)}
#: Ranges of the ``tpe`` sampler (and the distributions every trial records, grid trials included).
SEARCH_RANGES: dict[str, tuple[float, float]] = {"alpha": (0.5, 3.0), "beta": (0.25, 2.0), "gamma": (0.05, 1.0)}
#: Evaluation env seed = this + training seed (same offset as ``sb3_colregs.train``).
EVAL_SEED_OFFSET = 1_000_000
OBJECTIVE_FORMULA = "success_rate * compliance_term - unsafe_rate"
#: Optuna heartbeat: a RUNNING trial without a heartbeat for GRACE_PERIOD_S is failed and re-queued on resume.
HEARTBEAT_INTERVAL_S = 30
GRACE_PERIOD_S = 90
_COUNTED_KEYS = ("success_rate", "collision_rate", "grounding_rate", "timeout_rate", "unsafe_rate")


def aggregate_episodes(episodes: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Pool per-episode ``info["episode_metrics"]`` dicts into the components of the objective.

    :param episodes: episode metrics (keys ``success``, ``collision``, ``grounding``, ``timeout``,
        ``compliance_rate`` (None without an encounter)).
    :return: ``success_rate``, ``collision_rate``, ``grounding_rate``, ``timeout_rate``, ``unsafe_rate``
        (collision or grounding), ``compliance_rate`` (None when no episode had an encounter),
        ``compliance_term`` (the value used in J), ``n_episodes`` and ``n_episodes_with_encounters``.
    :raises ValueError: for an empty list.
    """
    if not episodes:
        raise ValueError("aggregate_episodes needs at least one episode")
    n = len(episodes)

    def rate(pred: Any) -> float:
        return sum(1 for ep in episodes if pred(ep)) / n

    rated = [float(ep["compliance_rate"]) for ep in episodes if ep.get("compliance_rate") is not None]
    compliance = sum(rated) / len(rated) if rated else None
    return {
        "success_rate": rate(lambda ep: bool(ep["success"])),
        "collision_rate": rate(lambda ep: bool(ep["collision"])),
        "grounding_rate": rate(lambda ep: bool(ep["grounding"])),
        "timeout_rate": rate(lambda ep: bool(ep["timeout"])),
        "unsafe_rate": rate(lambda ep: bool(ep["collision"]) or bool(ep["grounding"])),
        "compliance_rate": compliance,
        "compliance_term": 1.0 if compliance is None else compliance,
        "n_episodes": n,
        "n_episodes_with_encounters": len(rated),
    }


def objective_value(metrics: dict[str, Any]) -> float:
    """The weight-independent objective ``J = success_rate · compliance_term − unsafe_rate`` (module docstring).

    :param metrics: a dict with ``success_rate``, ``compliance_term`` and ``unsafe_rate`` (as returned by
        :func:`aggregate_episodes` or stored in a trial's user attrs).
    :return: J in [−1, 1].
    """
    return float(metrics["success_rate"]) * float(metrics["compliance_term"]) - float(metrics["unsafe_rate"])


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

    def model_kwargs(self) -> tuple[dict[str, Any], int]:
        """TESAC kwargs (``policy`` included) and n_envs, resolved as ``python -m sb3_colregs.train`` does."""
        from sb3_colregs.train import resolve_model_kwargs

        ns = argparse.Namespace(hp=copy.deepcopy(self.hyperparams), hp_path="hyperparams", algo="tesac",
                                preset=self.preset, encoder=None, no_per=False, learning_starts=self.learning_starts,
                                buffer_size=self.buffer_size, n_timesteps=self.n_timesteps, n_envs=self.n_envs)
        kwargs, _, n_envs = resolve_model_kwargs(ns)
        kwargs.pop("_preset", None)
        kwargs.setdefault("policy", "MultiInputPolicy")
        return kwargs, n_envs


def train_and_evaluate(
    cfg: TuneConfig, weights: dict[str, float], seed: int, save_path: Path | None = None, device: str = "auto"
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Train TE-SAC with the reward weights on one seed and evaluate it on held-out episodes.

    :param cfg: the study configuration.
    :param weights: ``{"alpha": α, "beta": β, "gamma": γ}``.
    :param seed: training seed (the evaluation env is seeded ``EVAL_SEED_OFFSET + seed``).
    :param save_path: where to save the trained model (None: not saved).
    :param device: torch device.
    :return: ``(summary, episodes)``: the summary has the :func:`aggregate_episodes` components of this seed,
        ``eval_mean_reward``, ``train_time_s`` and ``model``; ``episodes`` the per-episode metrics.
    """
    from sb3_colregs.tesac import TESAC
    from sb3_colregs.tesac.callbacks import evaluate_episodes
    from sb3_colregs.train import build_vec_env

    model_kwargs, n_envs = cfg.model_kwargs()
    policy = model_kwargs.pop("policy")
    train_kwargs = {**cfg.env_kwargs, "reward": RewardConfig(**weights)}
    venv = build_vec_env(cfg.env_id, n_envs, seed, train_kwargs, None, False)
    eval_env = build_vec_env(cfg.env_id, 1, EVAL_SEED_OFFSET + seed, dict(cfg.env_kwargs), None, False, "dummy")
    try:
        model = TESAC(policy, venv, seed=seed, device=device, verbose=0, **model_kwargs)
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


# --------------------------------------------------------------------------------------------- command line
def _grid_values(name: str, values: Sequence[float] | None) -> tuple[float, ...]:
    vals = tuple(float(v) for v in (values if values is not None else DEFAULT_GRID[name]))
    lo, hi = SEARCH_RANGES[name]
    if not vals or len(set(vals)) != len(vals) or not all(lo <= v <= hi for v in vals):
        raise ValueError(f"--grid-{name} must be distinct values in [{lo}, {hi}], got {list(vals)}")
    return vals


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """Parse and validate the command line; nothing is trained before every check has passed."""
    p = argparse.ArgumentParser(prog="python -m sb3_colregs.tune", description=__doc__.split("\n\n")[0])
    p.add_argument("--env", default="ColregsCrossing-v0", help="registered env id (default ColregsCrossing-v0)")
    p.add_argument("--trials", type=int, required=True, help="finished trials the study should have (resumable)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="training seeds per trial (default 0 1 2)")
    p.add_argument("--n-timesteps", type=int, required=True, help="training steps per seed")
    p.add_argument("--eval-episodes", type=int, default=20, help="held-out evaluation episodes per seed")
    p.add_argument("--storage", required=True, help="Optuna RDB URL, e.g. sqlite:///study.db")
    p.add_argument("--study-name", required=True)
    p.add_argument("--out", required=True, help="folder for trials.csv, best.json and models/")
    p.add_argument("--sampler", choices=("grid", "tpe"), default="grid")
    p.add_argument("--sampler-seed", type=int, default=0,
                   help="sampler seed (grid: only the study's first run's seed is used, see the docs)")
    for name in WEIGHTS:
        p.add_argument(f"--grid-{name}", type=float, nargs="+", default=None,
                       help=f"grid values of {name} (default {' '.join(map(str, DEFAULT_GRID[name]))})")
    p.add_argument("--preset", default="cpu", help="TE-SAC preset: cpu or paper (default cpu)")
    p.add_argument("--hyperparams", default=None, help="rl-zoo3-style YAML (default hyperparams/tesac.yml)")
    p.add_argument("--env-kwargs", default=None, help="JSON dict for gymnasium.make (not 'reward')")
    p.add_argument("--learning-starts", type=int, default=None)
    p.add_argument("--buffer-size", type=int, default=None)
    p.add_argument("--n-envs", type=int, default=None)
    p.add_argument("--device", default="auto")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1; 0 = torch default)")
    args = p.parse_args(argv)

    from sb3_colregs.train import _default_hyperparams_path, load_hyperparams

    if args.trials < 1:
        p.error(f"--trials must be >= 1, got {args.trials}")
    if args.threads < 0:
        p.error("--threads must be >= 0")
    if "://" not in args.storage:
        p.error(f"--storage must be an Optuna RDB URL such as sqlite:///study.db, got {args.storage!r}")
    if not args.study_name.strip():
        p.error("--study-name must not be empty")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        p.error(f"--out {out} exists and is not a folder")
    env_kwargs: Any = {}
    if args.env_kwargs is not None:
        try:
            env_kwargs = json.loads(args.env_kwargs)
        except json.JSONDecodeError as exc:
            p.error(f"--env-kwargs is not JSON: {exc}")
        if not isinstance(env_kwargs, dict):
            p.error("--env-kwargs must be a JSON object")
    try:
        args.grid = {name: _grid_values(name, getattr(args, f"grid_{name}")) for name in WEIGHTS}
        hp_path = Path(args.hyperparams) if args.hyperparams else _default_hyperparams_path("tesac")
        hp = load_hyperparams(hp_path, args.env) if args.env in gym.registry else {}
        args.cfg = TuneConfig(env_id=args.env, seeds=tuple(args.seeds), n_timesteps=args.n_timesteps,
                              eval_episodes=args.eval_episodes, preset=args.preset, env_kwargs=env_kwargs,
                              hyperparams=hp, learning_starts=args.learning_starts, buffer_size=args.buffer_size,
                              n_envs=args.n_envs)
    except ValueError as exc:
        p.error(str(exc))
    return args


def _check_buildable(cfg: TuneConfig) -> None:
    """One env reset and one model construction (tiny buffer), so bad options fail before any training."""
    from sb3_colregs.tesac import TESAC
    from sb3_colregs.train import build_vec_env

    try:
        venv = build_vec_env(cfg.env_id, 1, 0, {**cfg.env_kwargs, "reward": RewardConfig()}, None, False, "dummy")
    except Exception as exc:
        raise SystemExit(f"error: could not create {cfg.env_id} with {cfg.env_kwargs}: {exc}") from exc
    try:
        kwargs, _ = cfg.model_kwargs()
        policy = kwargs.pop("policy")
        kwargs["buffer_size"] = min(int(kwargs.get("buffer_size", 1_000_000)), 64)
        TESAC(policy, venv, device="cpu", **kwargs)
    except (TypeError, ValueError) as exc:
        raise SystemExit(f"error: invalid TE-SAC hyperparameters: {exc}") from exc
    finally:
        venv.close()


def _storage(url: str) -> Any:
    """An RDB storage with heartbeats, so that trials of a killed process are detected as stale."""
    import optuna

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            return optuna.storages.RDBStorage(url, heartbeat_interval=HEARTBEAT_INTERVAL_S,
                                              grace_period=GRACE_PERIOD_S)
    except Exception as exc:
        raise SystemExit(f"error: --storage {url!r} could not be opened: {exc}") from exc


def _counted(trial: Any) -> bool:
    """Finished trials that count towards ``--trials``: completed, pruned, or failed with an error."""
    from optuna.trial import TrialState

    return trial.state in (TrialState.COMPLETE, TrialState.PRUNED) or (
        trial.state == TrialState.FAIL and "error" in trial.user_attrs)


def _requeue_interrupted(study: Any) -> list[int]:
    """Re-queue (once) trials that failed without an error of their own: Ctrl-C, or stale after a kill."""
    import optuna
    from optuna.trial import TrialState

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        optuna.storages.fail_stale_trials(study)
    done = set(study.user_attrs.get("requeued", []))
    new = [t for t in study.get_trials(deepcopy=False)
           if t.state == TrialState.FAIL and "error" not in t.user_attrs and t.number not in done and t.params]
    for t in new:
        study.enqueue_trial(dict(t.params), user_attrs={"retry_of": t.number})
    if new:
        study.set_user_attr("requeued", sorted(done | {t.number for t in new}))
    return [t.number for t in new]


def _objective(cfg: TuneConfig, out: Path, device: str):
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
        metrics = aggregate_episodes(episodes)
        for key, value in metrics.items():
            trial.set_user_attr(key, value)
        trial.set_user_attr("per_seed", per_seed)
        trial.set_user_attr("duration_s", time.perf_counter() - start)
        value = objective_value(metrics)
        trial.set_user_attr("objective", value)
        return value

    return objective


_COLUMNS = ("number", "state", *WEIGHTS, "objective", "success_rate", "compliance_rate", "unsafe_rate",
            "collision_rate", "grounding_rate", "timeout_rate", "n_episodes", "duration_s", "error")


_TABLE_COLUMNS = {"number": "trial", "state": "state", "alpha": "α", "beta": "β", "gamma": "γ", "objective": "J",
                  "success_rate": "success", "compliance_rate": "compliance", "unsafe_rate": "unsafe",
                  "collision_rate": "collision", "grounding_rate": "grounding", "timeout_rate": "timeout",
                  "n_episodes": "episodes", "duration_s": "time s"}


def _rows(study: Any) -> list[dict[str, Any]]:
    rows = []
    for t in study.get_trials(deepcopy=False):
        row: dict[str, Any] = {"number": t.number, "state": t.state.name}
        row.update({name: t.params.get(name) for name in WEIGHTS})
        row["objective"] = t.value if t.values else None
        for key in _COLUMNS[6:-1]:
            row[key] = t.user_attrs.get(key)
        row["error"] = t.user_attrs.get("error")
        rows.append(row)
    return rows


def write_results(study: Any, out: Path, cfg: TuneConfig) -> None:
    """Write ``trials.csv`` and ``best.json`` and print the results table."""
    from optuna.trial import TrialState
    from rich.console import Console
    from rich.table import Table

    rows = _rows(study)
    out.mkdir(parents=True, exist_ok=True)
    with (out / "trials.csv").open("w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=_COLUMNS)
        writer.writeheader()
        writer.writerows({k: ("" if v is None else v) for k, v in row.items()} for row in rows)
    complete = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE]
    best = max(complete, key=lambda t: t.value) if complete else None
    counts: dict[str, int] = {}
    for t in study.get_trials(deepcopy=False):
        counts[t.state.name] = counts.get(t.state.name, 0) + 1
    summary = {
        "study_name": study.study_name,
        "objective": OBJECTIVE_FORMULA,
        "config": cfg.to_dict(),
        "trials_by_state": counts,
        "best": None if best is None else {"number": best.number, "value": best.value, "params": best.params,
                                           "user_attrs": best.user_attrs},
    }
    (out / "best.json").write_text(json.dumps(summary, indent=2, default=str), encoding="utf-8")

    def fmt(v: Any) -> str:
        if v is None:
            return "-"
        if isinstance(v, float):
            return f"{v:.3f}" if math.isfinite(v) else str(v)
        return str(v)

    table = Table(title=f"Optuna study {study.study_name!r}: J = {OBJECTIVE_FORMULA}")
    for col, header in _TABLE_COLUMNS.items():
        table.add_column(header, justify="left" if col == "state" else "right")
    for row in rows:
        style = "bold green" if best is not None and row["number"] == best.number else None
        table.add_row(*(fmt(row[c]) for c in _TABLE_COLUMNS), style=style)
    console = Console()
    # Not a terminal (a log file): rich would wrap at 80 columns and truncate every header.
    Console(width=max(console.width, 130)).print(table)
    for row in rows:
        if row["error"]:
            print(f"trial {row['number']} failed: {row['error']}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> Any:
    """Run (or resume) the study; returns the ``optuna.Study``."""
    args = parse_args(argv)
    cfg: TuneConfig = args.cfg
    import optuna
    import torch

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    _check_buildable(cfg)
    storage = _storage(args.storage)
    study = optuna.create_study(storage=storage, study_name=args.study_name, direction="maximize",
                                load_if_exists=True)
    if study.direction != optuna.study.StudyDirection.MAXIMIZE:
        raise SystemExit(f"error: study {args.study_name!r} exists and minimises; use another --study-name")
    stored = study.user_attrs.get("config")
    if stored is None:
        study.set_user_attr("config", cfg.to_dict())
        study.set_user_attr("objective", OBJECTIVE_FORMULA)
    elif stored != cfg.to_dict():
        diff = sorted(k for k in set(stored) | set(cfg.to_dict()) if stored.get(k) != cfg.to_dict().get(k))
        raise SystemExit(f"error: study {args.study_name!r} was created with different settings ({', '.join(diff)}); "
                         f"its trials would not be comparable: use the same options or another --study-name")
    requeued = _requeue_interrupted(study)
    if requeued:
        print(f"re-queued interrupted trial(s) {requeued} with their weights")
    if args.sampler == "grid":
        # GridSampler numbers the points of a grid shuffled by its seed and records those numbers in the
        # trials, so every run of one study must use the seed the study started with.
        grid_seed = study.user_attrs.get("grid_seed")
        if grid_seed is None:
            grid_seed = args.sampler_seed
            study.set_user_attr("grid_seed", grid_seed)
        sampler: Any = optuna.samplers.GridSampler({k: list(v) for k, v in args.grid.items()}, seed=grid_seed)
    else:
        # Offset by the trials so far: a resumed study must not replay the first run's random samples.
        sampler = optuna.samplers.TPESampler(seed=args.sampler_seed + len(study.trials))
    study.sampler = sampler
    remaining = args.trials - sum(1 for t in study.get_trials(deepcopy=False) if _counted(t))
    if args.sampler == "grid" and sampler.is_exhausted(study) and not requeued:
        print(f"every point of the grid has been evaluated in study {args.study_name!r}")
    elif remaining <= 0:
        print(f"study {args.study_name!r} already has {args.trials} finished trials")
    else:
        if args.threads:
            torch.set_num_threads(args.threads)
        try:
            study.optimize(_objective(cfg, out, args.device), n_trials=remaining, catch=(Exception,))
        finally:
            write_results(study, out, cfg)
        return study
    write_results(study, out, cfg)
    return study


if __name__ == "__main__":
    main()
