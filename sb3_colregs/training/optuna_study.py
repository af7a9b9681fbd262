"""The reward-weight study as an Optuna study: storage, samplers, resumption and the result files.

:func:`run_study` runs (or resumes) a study of :func:`~sb3_colregs.training.weights_study.make_objective` trials.
``trials`` is the number of finished trials the study should have, so calling it again with the same arguments
resumes the study and runs only the missing ones. The study stores its :class:`TuneConfig` and refuses to resume
with a different one (its trials would not be comparable). A trial that raises is recorded as FAIL with its
error and counts as finished; a trial interrupted by Ctrl-C, or left RUNNING by a killed process (detected by
Optuna's heartbeat once it is older than :data:`GRACE_PERIOD_S`), is re-queued with the same weights on resume.
"""

from __future__ import annotations

import csv
import json
import math
import sys
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from sb3_colregs.training.errors import SetupError
from sb3_colregs.training.weights_study import (
    OBJECTIVE_FORMULA,
    WEIGHTS,
    TuneConfig,
    check_buildable,
    grid_values,
    make_objective,
)

__all__ = ["GRACE_PERIOD_S", "HEARTBEAT_INTERVAL_S", "SAMPLERS", "run_study", "write_results"]

SAMPLERS = ("grid", "tpe")
#: Optuna heartbeat: a RUNNING trial without a heartbeat for GRACE_PERIOD_S is failed and re-queued on resume.
HEARTBEAT_INTERVAL_S = 30
GRACE_PERIOD_S = 90

_COLUMNS = ("number", "state", *WEIGHTS, "objective", "success_rate", "compliance_rate", "unsafe_rate",
            "collision_rate", "grounding_rate", "timeout_rate", "n_episodes", "duration_s", "error")
_TABLE_COLUMNS = {"number": "trial", "state": "state", "alpha": "α", "beta": "β", "gamma": "γ", "objective": "J",
                  "success_rate": "success", "compliance_rate": "compliance", "unsafe_rate": "unsafe",
                  "collision_rate": "collision", "grounding_rate": "grounding", "timeout_rate": "timeout",
                  "n_episodes": "episodes", "duration_s": "time s"}


def run_study(
    cfg: TuneConfig,
    *,
    storage: str,
    study_name: str,
    out: Path,
    trials: int,
    sampler: str = "grid",
    sampler_seed: int = 0,
    grid: Mapping[str, Sequence[float] | None] | None = None,
    device: str = "auto",
    threads: int = 1,
) -> Any:
    """Run (or resume) the study until it has ``trials`` finished trials; write the result files.

    :param cfg: what every trial trains and evaluates.
    :param storage: Optuna RDB URL, e.g. ``sqlite:///study.db``.
    :param study_name: the study's name in the storage.
    :param out: folder for ``trials.csv``, ``best.json`` and ``models/``.
    :param trials: finished trials the study should have.
    :param sampler: ``"grid"`` (the paper's grid search) or ``"tpe"`` (samples
        :data:`~sb3_colregs.training.weights_study.SEARCH_RANGES`).
    :param sampler_seed: sampler seed; for ``grid`` only the seed of the study's first run is used (the grid
        sampler numbers the shuffled grid points in the trials it records).
    :param grid: grid values per weight (missing or None: those of
        :data:`~sb3_colregs.training.weights_study.DEFAULT_GRID`).
    :param device: torch device.
    :param threads: torch threads (0 = torch's default).
    :return: the ``optuna.Study``.
    :raises ValueError: for bad arguments.
    :raises SetupError: when the env, the model or the storage cannot be used, or the study exists with other
        settings; raised before any trial runs.
    """
    import optuna

    if sampler not in SAMPLERS:
        raise ValueError(f"sampler must be one of {SAMPLERS}, got {sampler!r}")
    if trials < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    points = {name: grid_values(name, (grid or {}).get(name)) for name in WEIGHTS}
    out.mkdir(parents=True, exist_ok=True)
    check_buildable(cfg)
    study = optuna.create_study(storage=_storage(storage), study_name=study_name, direction="maximize",
                                load_if_exists=True)
    if study.direction != optuna.study.StudyDirection.MAXIMIZE:
        raise SetupError(f"study {study_name!r} exists and minimises; use another study name")
    stored = study.user_attrs.get("config")
    if stored is None:
        study.set_user_attr("config", cfg.to_dict())
        study.set_user_attr("objective", OBJECTIVE_FORMULA)
    elif stored != cfg.to_dict():
        diff = sorted(k for k in set(stored) | set(cfg.to_dict()) if stored.get(k) != cfg.to_dict().get(k))
        raise SetupError(f"study {study_name!r} was created with different settings ({', '.join(diff)}); "
                         f"its trials would not be comparable: use the same options or another study name")
    requeued = _requeue_interrupted(study)
    if requeued:
        print(f"re-queued interrupted trial(s) {requeued} with their weights")
    if sampler == "grid":
        # GridSampler numbers the points of a grid shuffled by its seed and records those numbers in the
        # trials, so every run of one study must use the seed the study started with.
        grid_seed = study.user_attrs.get("grid_seed")
        if grid_seed is None:
            grid_seed = sampler_seed
            study.set_user_attr("grid_seed", grid_seed)
        study.sampler = optuna.samplers.GridSampler({k: list(v) for k, v in points.items()}, seed=grid_seed)
    else:
        # Offset by the trials so far: a resumed study must not replay the first run's random samples.
        study.sampler = optuna.samplers.TPESampler(seed=sampler_seed + len(study.trials))
    remaining = trials - sum(1 for t in study.get_trials(deepcopy=False) if _counted(t))
    if sampler == "grid" and study.sampler.is_exhausted(study) and not requeued:
        print(f"every point of the grid has been evaluated in study {study_name!r}")
    elif remaining <= 0:
        print(f"study {study_name!r} already has {trials} finished trials")
    else:
        import torch

        if threads:
            torch.set_num_threads(threads)
        try:
            study.optimize(make_objective(cfg, out, device), n_trials=remaining, catch=(Exception,))
        finally:
            write_results(study, out, cfg)
        return study
    write_results(study, out, cfg)
    return study


def _storage(url: str) -> Any:
    """An RDB storage with heartbeats, so that trials of a killed process are detected as stale."""
    import optuna

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            return optuna.storages.RDBStorage(url, heartbeat_interval=HEARTBEAT_INTERVAL_S,
                                              grace_period=GRACE_PERIOD_S)
    except Exception as exc:
        raise SetupError(f"storage {url!r} could not be opened: {exc}") from exc


def _counted(trial: Any) -> bool:
    """Finished trials that count towards ``trials``: completed, pruned, or failed with an error."""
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
    """Write ``trials.csv`` and ``best.json`` into ``out`` and print the results table.

    :param study: the ``optuna.Study``.
    :param out: results folder.
    :param cfg: the study configuration (recorded in ``best.json``).
    """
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
