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
import os
import signal
import socket
import sys
import time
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

__all__ = ["GRACE_PERIOD_S", "HEARTBEAT_INTERVAL_S", "SAMPLERS", "open_storage", "run_study", "write_results"]

SAMPLERS = ("grid", "tpe")
#: Optuna heartbeat: a RUNNING trial without a heartbeat for GRACE_PERIOD_S is failed and re-queued on resume.
HEARTBEAT_INTERVAL_S = 30
GRACE_PERIOD_S = 90
#: s between looks at the study while this worker has nothing to pop but other trials still run.
POLL_S = 2.0
#: s after a heartbeat failure during which its retry (added by the failing worker right after) is awaited.
RETRY_GAP_S = 60.0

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
    heartbeat_interval: int = HEARTBEAT_INTERVAL_S,
    grace_period: int = GRACE_PERIOD_S,
    prepare_only: bool = False,
) -> Any:
    """Work on (or resume) the study until it has ``trials`` finished trials; write the result files.

    :param cfg: what every trial trains and evaluates.
    :param storage: an Optuna RDB URL (``sqlite:///study.db``, ``postgresql+psycopg2://user@host/db``) or
        ``journal:PATH`` (Optuna's journal file storage).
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
    :param heartbeat_interval: s between a running trial's heartbeats (RDB storages).
    :param grace_period: s without a heartbeat after which a RUNNING trial counts as killed.
    :param prepare_only: create the study and enqueue the grid, then return without training (a launcher
        does this once before it starts its workers).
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
    study = optuna.create_study(storage=open_storage(storage, heartbeat_interval, grace_period),
                                study_name=study_name, direction="maximize", load_if_exists=True)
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
    if sampler == "grid":
        order = _grid_order(points)
        trials = min(trials, len(order))
        _enqueue_missing(study, order[:trials])
    if prepare_only:
        return study
    import torch

    if threads:
        torch.set_num_threads(threads)
    try:
        _work(study, make_objective(cfg, out, device), trials)
    finally:
        write_results(study, out, cfg)
    return study


def _grid_order(points: Mapping[str, Sequence[float]]) -> list[dict[str, float]]:
    """The grid points in a fixed order: the product of the weights' values, α slowest."""
    import itertools

    return [dict(zip(WEIGHTS, combo)) for combo in itertools.product(*(points[name] for name in WEIGHTS))]


def _enqueue_missing(study: Any, plan: Sequence[Mapping[str, float]]) -> None:
    """Enqueue every planned grid point that has no WAITING, RUNNING or finished trial yet."""
    from optuna.trial import TrialState

    trials = study.get_trials(deepcopy=False)
    have = {_point_key(t) for t in trials
            if t.state in (TrialState.WAITING, TrialState.RUNNING) or _counted(t) or _retry_pending(t, trials)}
    for point in plan:
        if _key(point) not in have:
            study.enqueue_trial(dict(point))


def _key(params: Mapping[str, Any]) -> tuple[tuple[str, float], ...]:
    return tuple(sorted((k, round(float(v), 12)) for k, v in params.items()))


def _work(study: Any, objective: Any, trials: int) -> None:
    """This worker's loop: pop or sample trials until the study has ``trials`` finished ones."""
    import optuna
    from optuna.trial import TrialState

    def guarded(trial: Any) -> float:
        try:
            reason = _skip_reason(study, trial, trials)
            if reason is None:  # "worker" marks the trials that train, and where
                trial.set_user_attr("worker", f"{socket.gethostname()}:{os.getpid()}")
        except KeyboardInterrupt:
            trial.set_user_attr("interrupted", True)
            raise
        if reason is not None:
            trial.set_user_attr("skipped", reason)
            raise optuna.TrialPruned(reason)
        return objective(trial)

    previous = signal.getsignal(signal.SIGTERM)
    if _main_thread():
        signal.signal(signal.SIGTERM, _raise_interrupt)  # a batch scheduler's SIGTERM ends a trial like Ctrl-C
    try:
        while True:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                optuna.storages.fail_stale_trials(study)
            all_trials = study.get_trials(deepcopy=False)
            finished = sum(_counted(t) for t in all_trials)
            # A heartbeat-failed trial whose retry another worker is about to add still holds its grid point:
            # sampling now would give that point to a fresh trial and leave the retry a duplicate.
            running = sum(t.state == TrialState.RUNNING or _retry_pending(t, all_trials) for t in all_trials)
            waiting = sum(t.state == TrialState.WAITING for t in all_trials)
            if finished >= trials:
                # A retry added after its point was completed by another trial would stay WAITING for ever (and
                # be skipped by the next run's first worker): pop it now; the guard skips it as a duplicate.
                done = {_point_key(t) for t in all_trials if _counted(t)}
                if any(t.state == TrialState.WAITING and _point_key(t) in done for t in all_trials):
                    study.optimize(guarded, n_trials=1, catch=(Exception,))
                    continue
                return
            if waiting == 0 and finished + running >= trials:
                if running == 0:
                    return
                time.sleep(POLL_S)  # another worker's trial may still fail and come back as a retry
                continue
            try:
                study.optimize(guarded, n_trials=1, catch=(Exception,))
            except KeyboardInterrupt:
                requeued = _requeue_interrupted(study)
                if requeued:
                    print(f"interrupted; re-queued trial(s) {requeued} with their weights", file=sys.stderr)
                raise
    finally:
        if _main_thread():
            signal.signal(signal.SIGTERM, previous)


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def _skip_reason(study: Any, trial: Any, trials: int) -> str | None:
    """Why this RUNNING trial must not train (module docstring, "Guard"), or None."""
    from optuna.trial import TrialState

    me = study._storage.get_trial(trial._trial_id)
    trials_now = study.get_trials(deepcopy=False)
    # A heartbeat-failed trial whose retry is on its way still owns its point: a fresh trial that the sampler gave
    # that point in the gap (another worker popped the WAITING trial this one was meant to take) is the duplicate.
    active = [t for t in trials_now
              if (t.state == TrialState.RUNNING and "skipped" not in t.user_attrs) or _counted(t)
              or _retry_pending(t, trials_now)]
    earlier = [t for t in active if t.number != me.number and _order(t) < _order(me)]
    key = _point_key(me)
    for t in earlier:
        if key is not None and _point_key(t) == key:
            return f"duplicate of trial {t.number}"
    # A retry already WAITING owns its point too: a duplicate enqueued by a racing worker's start-up has a lower
    # number, so Optuna pops it first, and training it would leave the retry (the killed trial's) skipped.
    if key is not None and "failed_trial" not in me.system_attrs:
        for t in trials_now:
            if (t.state == TrialState.WAITING and "failed_trial" in t.system_attrs and t.number != me.number
                    and _point_key(t) == key):
                return f"duplicate of trial {t.number} (the retry of trial {t.system_attrs['failed_trial']})"
    if len(earlier) >= trials:
        return f"over budget: {trials} trials are already finished or running"
    return None


def _point_key(trial: Any) -> tuple[tuple[str, float], ...] | None:
    """The weights a trial trains with: its enqueued ``fixed_params`` (the whole point, also for a trial killed
    after suggesting only some of them, and for its retry, which Optuna gives the killed trial's system attributes
    and partial params), else its suggested params; None for a TPE trial that has not sampled yet (it cannot
    duplicate a grid point)."""
    params = trial.system_attrs.get("fixed_params") or trial.params
    return _key(params) if params else None


def _order(trial: Any) -> tuple[float, int]:
    start = trial.datetime_start.timestamp() if trial.datetime_start is not None else math.inf
    return (start, trial.number)


def open_storage(url: str, heartbeat_interval: int = HEARTBEAT_INTERVAL_S, grace_period: int = GRACE_PERIOD_S) -> Any:
    """The storage of ``url``: RDB (SQLite, PostgreSQL, ...) with heartbeats and one retry of a killed trial,
    or ``journal:PATH`` for Optuna's journal file storage (no heartbeats).

    :raises SetupError: when the storage cannot be opened.
    """
    import optuna

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            if url.startswith("journal:"):
                path = url[len("journal:"):]
                return optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(path))
            return optuna.storages.RDBStorage(
                url, heartbeat_interval=heartbeat_interval, grace_period=grace_period,
                heartbeat_stale_trial_callback=_retry_callback(optuna)(max_retry=1),
            )
    except Exception as exc:
        raise SetupError(f"storage {url!r} could not be opened: {exc}") from exc


def _retry_callback(optuna: Any) -> Any:
    """Optuna's retry-once callback for heartbeat-stale trials (renamed in Optuna 4.9)."""
    renamed = getattr(optuna.storages, "RetryHeartbeatStaleTrialCallback", None)
    return renamed or optuna.storages.RetryFailedTrialCallback


def _retry_pending(trial: Any, trials: Sequence[Any]) -> bool:
    """True for a trial failed by the heartbeat (its worker was killed) whose retry is not in the study yet.

    ``fail_stale_trials`` sets the state first and adds the retry after, so another worker can see the gap.
    A trial that is itself a retry is not retried again (``max_retry=1``); a failure older than
    :data:`RETRY_GAP_S` gets no retry any more (so a worker never waits forever on one).
    """
    from optuna.trial import TrialState

    if trial.state != TrialState.FAIL or "failed_trial" in trial.system_attrs:
        return False
    if trial.datetime_complete is None or time.time() - trial.datetime_complete.timestamp() > RETRY_GAP_S:
        return False
    if any(key in trial.user_attrs for key in ("error", "interrupted", "skipped")):
        return False
    return not any(t.system_attrs.get("failed_trial") == trial.number for t in trials)


def _counted(trial: Any) -> bool:
    """Finished trials that count towards ``trials``: completed, pruned, or failed with an error."""
    from optuna.trial import TrialState

    if "skipped" in trial.user_attrs:  # a guarded duplicate or over-budget trial did no work
        return False
    return trial.state in (TrialState.COMPLETE, TrialState.PRUNED) or (
        trial.state == TrialState.FAIL and "error" in trial.user_attrs)


def _requeue_interrupted(study: Any) -> list[int]:
    """Re-queue (once) trials interrupted by Ctrl-C or SIGTERM, with their weights."""
    import optuna
    from optuna.trial import TrialState

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        optuna.storages.fail_stale_trials(study)
    done = set(study.user_attrs.get("requeued", []))
    trials = study.get_trials(deepcopy=False)
    # Stale trials of killed workers are retried by Optuna's RetryFailedTrialCallback (its copies name them in
    # ``failed_trial``); only Ctrl-C / SIGTERM interruptions are re-queued here.
    retried = {t.system_attrs.get("failed_trial") for t in trials}
    # A trial interrupted between its suggestions has partial params: a grid trial's whole point is its enqueued
    # ``fixed_params``.
    new = [t for t in trials if t.state == TrialState.FAIL and t.user_attrs.get("interrupted")
           and (t.system_attrs.get("fixed_params") or t.params) and t.number not in done and t.number not in retried]
    for t in new:
        study.enqueue_trial(dict(t.system_attrs.get("fixed_params") or t.params), user_attrs={"retry_of": t.number})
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
