"""Reward-weight studies on many workers: exactly one finished trial per grid point, nothing duplicated or lost.

Against a real PostgreSQL server that this module starts itself (Debian's ``postgresql`` package, installed by
``.ci/run``; unix socket only, no TCP port), and against SQLite. Every worker is a real ``python -m
sb3_colregs.tune`` process with small trials (1,000 env steps, 2 gradient steps and one evaluation episode of
a 600 m crossing: long enough to be caught running, cheap in CPU).
"""

from __future__ import annotations

import glob
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import optuna
import pytest
from optuna.trial import TrialState

SHORT = '{"scenario_kwargs": {"route_length": 600.0}}'
GRID = ["--sampler", "grid", "--grid-alpha", "1.0", "2.0", "--grid-beta", "1.0", "--grid-gamma", "0.1", "0.3"]
POINTS = {(a, 1.0, g) for a in (1.0, 2.0) for g in (0.1, 0.3)}


def _argv(storage: str, out: Path, trials: int = 4, *extra: str) -> list[str]:
    return [sys.executable, "-m", "sb3_colregs.tune", "--env", "ColregsCrossing-v0", "--trials", str(trials),
            "--seeds", "0", "--n-timesteps", "1000", "--eval-episodes", "1", "--storage", storage, "--study-name", "s",
            "--out", str(out), "--learning-starts", "998", "--buffer-size", "500", "--env-kwargs", SHORT,
            "--heartbeat-interval", "1", "--grace-period", "4", *GRID, *extra]


def _env() -> dict[str, str]:
    return {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}


def _pg_bin(name: str) -> str | None:
    found = shutil.which(name)
    if found:
        return found
    candidates = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"))
    return candidates[-1] if candidates else None


@pytest.fixture(scope="module")
def postgres_url():
    initdb, pg_ctl = _pg_bin("initdb"), _pg_bin("pg_ctl")
    if initdb is None or pg_ctl is None:
        message = "PostgreSQL server binaries (initdb, pg_ctl) not found: apt-get install postgresql"
        if os.environ.get("CI"):
            pytest.fail(message + " (CI must run this test: .ci/run installs them)")
        pytest.skip(message)
    pytest.importorskip("psycopg2", reason="psycopg2 is needed for the PostgreSQL storage (pip install -e '.[test]')")
    # Not tmp_path: the server runs as the postgres user, who cannot enter pytest's 0700 folders, and a unix socket
    # path must stay under ~107 bytes.
    root = Path(tempfile.mkdtemp(prefix="sb3c_pg_"))
    data, sock = root / "data", root / "sock"
    sock.mkdir()
    as_user: list[str] = []
    if os.geteuid() == 0:  # initdb refuses to run as root: run the server as Debian's postgres user
        shutil.chown(root, "postgres")
        shutil.chown(sock, "postgres")
        as_user = ["runuser", "-u", "postgres", "--"]
    with socket.socket() as s:  # a free number for the socket file name (no TCP listener is opened)
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    subprocess.run([*as_user, initdb, "-D", str(data), "-U", "postgres", "--auth=trust", "-E", "UTF8"], check=True,
                   capture_output=True)
    subprocess.run([*as_user, pg_ctl, "-D", str(data), "-w", "-l", str(root / "log"), "-o",
                    f"-c listen_addresses='' -k {sock} -p {port}", "start"], check=True, capture_output=True)
    try:
        import psycopg2

        conn = psycopg2.connect(host=str(sock), port=port, user="postgres", dbname="postgres")
        conn.autocommit = True
        conn.cursor().execute("CREATE DATABASE optuna")
        conn.close()
        yield f"postgresql+psycopg2://postgres@/optuna?host={sock}&port={port}"
    finally:
        subprocess.run([*as_user, pg_ctl, "-D", str(data), "-m", "fast", "stop"], capture_output=True)
        shutil.rmtree(root, ignore_errors=True)


def _trials(storage: str) -> list[optuna.trial.FrozenTrial]:
    return optuna.load_study(study_name="s", storage=storage).trials


def _point(t: optuna.trial.FrozenTrial) -> tuple[float, float, float]:
    return (t.params["alpha"], t.params["beta"], t.params["gamma"])


def _enqueued_point(t: optuna.trial.FrozenTrial) -> tuple[float, float, float]:
    """The grid point Optuna enqueued for ``t``: a worker killed between its suggestions leaves partial params."""
    fixed = t.system_attrs["fixed_params"]
    return (fixed["alpha"], fixed["beta"], fixed["gamma"])


def _assert_exactly_once(storage: str) -> list[optuna.trial.FrozenTrial]:
    trials = _trials(storage)
    complete = Counter(_point(t) for t in trials if t.state == TrialState.COMPLETE)
    dump = "\n".join(f"{t.number} {t.state.name} {t.params} {sorted(t.user_attrs)} {t.system_attrs}" for t in trials)
    assert set(complete) == POINTS, f"grid points without a COMPLETE trial: {POINTS - set(complete)}\n{dump}"
    assert max(complete.values()) == 1, f"duplicated grid points: {complete}"
    # No trial trained twice: every other trial is a guarded skip (no work) or the killed one.
    assert all(t.state == TrialState.COMPLETE or "skipped" in t.user_attrs or t.state == TrialState.FAIL
               for t in trials), f"a trial neither complete, skipped nor failed:\n{dump}"
    return trials


def test_three_workers_on_postgres_one_killed_mid_trial(postgres_url, tmp_path):
    out = tmp_path / "out"
    # Three independent workers started together, as the same command on three machines would be.
    workers = [subprocess.Popen(_argv(postgres_url, out), env=_env(), stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True) for _ in range(3)]
    by_pid = {w.pid: w for w in workers}
    deadline = time.monotonic() + 240
    killed_trial, victim = None, None
    while killed_trial is None and time.monotonic() < deadline:
        time.sleep(0.2)
        try:
            running = [t for t in _trials(postgres_url) if t.state == TrialState.RUNNING
                       and "skipped" not in t.user_attrs
                       and int(t.user_attrs.get("worker", ":0").rsplit(":", 1)[1]) in by_pid]
        except KeyError:  # the study does not exist yet
            continue
        if running:  # kill the worker of the first trial seen training
            victim = by_pid[int(running[0].user_attrs["worker"].rsplit(":", 1)[1])]
            os.kill(victim.pid, signal.SIGKILL)
            killed_trial = running[0].number
    assert killed_trial is not None, "no trial was seen running"
    victim.wait()
    for w in workers:
        if w is victim:
            continue
        _, err = w.communicate(timeout=max(1.0, deadline - time.monotonic()))
        assert w.returncode == 0, err[-3000:]
    trials = _assert_exactly_once(postgres_url)
    failed = [t for t in trials if t.state == TrialState.FAIL]
    assert [t.number for t in failed] == [killed_trial]  # failed by the heartbeat, not by an error of its own
    retries = [t for t in trials if t.system_attrs.get("failed_trial") == killed_trial]
    dump = "\n".join(f"{t.number} {t.state.name} {t.params} {t.user_attrs} {t.system_attrs}" for t in trials)
    assert len(retries) == 1 and retries[0].state == TrialState.COMPLETE, dump  # retried exactly once
    assert _point(retries[0]) == _enqueued_point(failed[0])


def test_n_workers_on_sqlite_never_overshoot(tmp_path):
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    run = subprocess.run(_argv(storage, tmp_path / "out", 3, "--n-workers", "2"), env=_env(), capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    trials = _trials(storage)
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    assert len(complete) == 3 and len({_point(t) for t in complete}) == 3  # 2 workers, --trials 3: exactly 3
    # Raising --trials to the whole grid later adds exactly the missing point.
    run = subprocess.run(_argv(storage, tmp_path / "out", 4), env=_env(), capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    _assert_exactly_once(storage)


def test_sigterm_mid_trial_then_an_immediate_rerun_finishes_the_trial(tmp_path):
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    worker = subprocess.Popen(_argv(storage, tmp_path / "out", 1), env=_env(), stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        time.sleep(0.2)
        try:
            if any(t.state == TrialState.RUNNING and "worker" in t.user_attrs for t in _trials(storage)):
                break
        except KeyError:
            continue
    worker.send_signal(signal.SIGTERM)
    _, err = worker.communicate(timeout=120)
    assert worker.returncode != 0 and "re-queued" in err
    rerun = subprocess.run(_argv(storage, tmp_path / "out", 1), env=_env(), capture_output=True, text=True,
                           timeout=300)
    assert rerun.returncode == 0, rerun.stderr[-3000:]
    trials = _trials(storage)
    assert [t.state for t in trials] == [TrialState.FAIL, TrialState.COMPLETE]
    assert trials[1].user_attrs["retry_of"] == 0 and _point(trials[1]) == _enqueued_point(trials[0])
