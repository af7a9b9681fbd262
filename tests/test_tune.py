"""Tests of the reward-weight study (``python -m sb3_colregs.tune``, :mod:`sb3_colregs.training.weights_study`).

One tiny real study (2 trials of 100 steps, 1 seed, 1 evaluation episode on a short crossing) checks the
objective, the grid, the outputs and resumption; the orchestration paths (failures, interruptions, mismatched
settings, bad arguments) use a stand-in for the training function so they cost no training.
"""

from __future__ import annotations

import csv
import datetime
import json
from pathlib import Path

import optuna
import pytest

from sb3_colregs import tune
from sb3_colregs.training import weights_study

SHORT_CROSSING = json.dumps({"scenario_kwargs": {"route_length": 600.0}})


def _argv(tmp_path: Path, *extra: str, trials: int = 1, name: str = "s") -> list[str]:
    return ["--env", "ColregsCrossing-v0", "--trials", str(trials), "--seeds", "0", "--n-timesteps", "100",
            "--eval-episodes", "1", "--storage", f"sqlite:///{tmp_path / 'study.db'}", "--study-name", name,
            "--out", str(tmp_path / "out"), "--learning-starts", "50", "--buffer-size", "500",
            "--env-kwargs", SHORT_CROSSING, *extra]


def _episode(success=False, collision=False, grounding=False, timeout=False, encounters=(0, 0)) -> dict:
    """An ``info["episode_metrics"]``-shaped dict; ``encounters`` = (compliant, total)."""
    n_ok, n = encounters
    rate = n_ok / n if n else None
    return {"success": success, "collision": collision, "grounding": grounding, "timeout": timeout,
            "n_encounters": n, "compliance": {"n_encounters": n, "n_compliant": n_ok, "compliance_rate": rate},
            "compliance_rate": rate}


def _load(tmp_path: Path, name: str = "s") -> optuna.Study:
    return optuna.load_study(study_name=name, storage=f"sqlite:///{tmp_path / 'study.db'}")


# ---------------------------------------------------------------------------------------------- the objective
def test_aggregate_and_objective_by_hand() -> None:
    episodes = [
        _episode(success=True, encounters=(1, 1)),
        _episode(collision=True, grounding=True),  # both flags: one unsafe episode, not two
        _episode(grounding=True, encounters=(1, 2)),
        _episode(timeout=True, encounters=(0, 1)),
    ]
    m = weights_study.aggregate_episodes(episodes)
    assert m["success_rate"] == 0.25
    assert m["collision_rate"] == 0.25
    assert m["grounding_rate"] == 0.5
    assert m["timeout_rate"] == 0.25
    assert m["unsafe_rate"] == 0.5
    assert m["compliance_rate"] == pytest.approx(0.5)  # (1 + 1 + 0) compliant / (1 + 2 + 1) encounters
    assert m["n_episodes_with_encounters"] == 3 and m["n_encounters"] == 4
    assert weights_study.objective_value(m) == pytest.approx(0.25 * 0.5 - 0.5)


def test_objective_without_encounters_uses_compliance_one() -> None:
    m = weights_study.aggregate_episodes([_episode(success=True), _episode(success=True), _episode(timeout=True)])
    assert m["compliance_rate"] is None and m["compliance_term"] == 1.0
    assert weights_study.objective_value(m) == pytest.approx(2 / 3)
    with pytest.raises(ValueError, match="at least one episode"):
        weights_study.aggregate_episodes([])


def test_default_grid_inside_search_ranges_and_contains_paper_weights() -> None:
    for name, values in weights_study.DEFAULT_GRID.items():
        lo, hi = weights_study.SEARCH_RANGES[name]
        assert all(lo <= v <= hi for v in values)
    paper = {"alpha": 1.5, "beta": 1.0, "gamma": 0.3}  # RewardConfig defaults, Chen et al. 2025 Sec. 3.4.1
    assert all(paper[k] in weights_study.DEFAULT_GRID[k] for k in paper)


# -------------------------------------------------------------------------------------- a tiny real study
def test_tiny_study_grid_outputs_and_resume(tmp_path: Path, monkeypatch) -> None:
    from stable_baselines3 import SAC

    grid = ["--sampler", "grid", "--grid-alpha", "1.0", "2.0", "--grid-beta", "1.0", "--grid-gamma", "0.3"]
    tune.main(_argv(tmp_path, *grid, trials=1))
    study = _load(tmp_path)
    (t0,) = study.trials
    assert t0.state == optuna.trial.TrialState.COMPLETE
    ua = t0.user_attrs
    # The objective is the documented formula applied to the recorded components.
    assert t0.value == pytest.approx(ua["success_rate"] * ua["compliance_term"] - ua["unsafe_rate"])
    assert -1.0 <= t0.value <= 1.0
    # One seed, one episode: the pooled components equal that seed's components.
    (seed0,) = ua["per_seed"]
    for key in ("success_rate", "unsafe_rate", "compliance_rate", "timeout_rate"):
        assert ua[key] == seed0[key]
    assert ua["n_episodes"] == 1
    assert t0.params["beta"] == 1.0 and t0.params["gamma"] == 0.3 and t0.params["alpha"] in (1.0, 2.0)
    model = SAC.load(seed0["model"], buffer_size=1)
    assert model.num_timesteps == 100

    with (tmp_path / "out" / "trials.csv").open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1 and rows[0]["state"] == "COMPLETE"
    assert float(rows[0]["objective"]) == pytest.approx(t0.value)
    best = json.loads((tmp_path / "out" / "best.json").read_text(encoding="utf-8"))
    assert best["best"]["number"] == 0 and best["best"]["value"] == pytest.approx(t0.value)
    assert best["objective"] == weights_study.OBJECTIVE_FORMULA

    # Resume (the second trial trains with a stand-in to keep the test short): the same study gains exactly
    # one trial, at the other grid point; trial 0 is untouched.
    calls: list = []
    monkeypatch.setattr(weights_study, "train_and_evaluate", _fake_success(calls))
    tune.main(_argv(tmp_path, *grid, trials=2))
    assert len(calls) == 1
    study = _load(tmp_path)
    assert [t.number for t in study.trials] == [0, 1]
    assert study.trials[0].datetime_start == t0.datetime_start and study.trials[0].value == t0.value
    assert {t.params["alpha"] for t in study.trials} == {1.0, 2.0}
    assert all(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)

    # The grid is exhausted: asking for more trials runs none.
    tune.main(_argv(tmp_path, *grid, trials=5))
    assert len(_load(tmp_path).trials) == 2 and len(calls) == 1


# ------------------------------------------------------------------------ orchestration with a stand-in
def _fake_success(calls: list) -> object:
    def fake(cfg, weights, seed, save_path=None, device="auto"):
        calls.append((dict(weights), seed))
        eps = [_episode(success=True, encounters=(1, 2)), _episode(collision=True, encounters=(1, 1))]
        return {"seed": seed, **weights_study.aggregate_episodes(eps), "model": None}, eps

    return fake


def test_failing_trial_is_recorded_and_the_study_goes_on(tmp_path: Path, monkeypatch) -> None:
    calls: list = []
    ok = _fake_success(calls)

    def flaky(cfg, weights, seed, save_path=None, device="auto"):
        if not calls:
            calls.append("boom")
            raise RuntimeError("boom")
        return ok(cfg, weights, seed, save_path, device)

    monkeypatch.setattr(weights_study, "train_and_evaluate", flaky)
    tune.main(_argv(tmp_path, "--sampler", "tpe", "--seeds", "3", "4", trials=2))
    t0, t1 = _load(tmp_path).trials
    assert t0.state == optuna.trial.TrialState.FAIL and t0.user_attrs["error"] == "RuntimeError: boom"
    assert t1.state == optuna.trial.TrialState.COMPLETE
    # Two seeds × the two stand-in episodes: success 2/4, unsafe 2/4, compliance (1+1+1+1)/(2+1+2+1) encounters.
    assert t1.value == pytest.approx(0.5 * (4 / 6) - 0.5)
    assert [seed for _, seed in calls[1:]] == [3, 4]
    rows = list(csv.DictReader((tmp_path / "out" / "trials.csv").open(encoding="utf-8")))
    assert rows[0]["state"] == "FAIL" and rows[0]["error"] == "RuntimeError: boom"
    # A failed trial counts as finished: re-running with --trials 2 trains nothing more.
    tune.main(_argv(tmp_path, "--sampler", "tpe", "--seeds", "3", "4", trials=2))
    assert len(_load(tmp_path).trials) == 2 and len(calls) == 3


def test_interrupted_trial_is_requeued_with_its_weights(tmp_path: Path, monkeypatch) -> None:
    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(weights_study, "train_and_evaluate", interrupt)
    with pytest.raises(KeyboardInterrupt):
        tune.main(_argv(tmp_path, "--sampler", "tpe", trials=1))
    # Re-queued at once (not only on the next run), so an immediate rerun resumes it.
    t0, waiting = _load(tmp_path).trials
    assert t0.state == optuna.trial.TrialState.FAIL and t0.user_attrs["interrupted"] is True
    assert waiting.state == optuna.trial.TrialState.WAITING and waiting.user_attrs["retry_of"] == 0

    calls: list = []
    monkeypatch.setattr(weights_study, "train_and_evaluate", _fake_success(calls))
    tune.main(_argv(tmp_path, "--sampler", "tpe", trials=1))
    t0, t1 = _load(tmp_path).trials
    assert t1.state == optuna.trial.TrialState.COMPLETE and t1.user_attrs["retry_of"] == 0
    assert t1.params == t0.params and calls[0][0] == t0.params


def test_resume_with_other_settings_is_refused(tmp_path: Path, monkeypatch) -> None:
    calls: list = []
    monkeypatch.setattr(weights_study, "train_and_evaluate", _fake_success(calls))
    tune.main(_argv(tmp_path, "--sampler", "tpe", trials=1))
    argv = _argv(tmp_path, "--sampler", "tpe", trials=2)
    argv[argv.index("--n-timesteps") + 1] = "200"
    with pytest.raises(SystemExit, match="n_timesteps"):
        tune.main(argv)
    assert len(calls) == 1


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"--env": "NoSuchEnv-v0"}, "not registered"),
        ({"--trials": "0"}, "--trials"),
        ({"--seeds": "-1"}, "seeds"),
        ({"--n-timesteps": "0"}, "n_timesteps"),
        ({"--eval-episodes": "0"}, "eval_episodes"),
        ({"--storage": "study.db"}, "RDB URL"),
        ({"--env-kwargs": "[1, 2]"}, "JSON object"),
        ({"--env-kwargs": '{"reward": 1}'}, "reward"),
        ({"--env-kwargs": "{nope"}, "not JSON"),
        ({"--preset": "huge"}, "preset"),
        ({"--grid-alpha": "9.0"}, "grid-alpha"),
        ({"--buffer-size": "0"}, "buffer_size"),
    ],
)
def test_bad_arguments_fail_before_training(tmp_path: Path, monkeypatch, capsys, change, message) -> None:
    calls: list = []
    monkeypatch.setattr(weights_study, "train_and_evaluate", _fake_success(calls))
    argv = _argv(tmp_path)
    for flag, value in change.items():
        if flag in argv:
            argv[argv.index(flag) + 1] = value
        else:
            argv += [flag, value]
    with pytest.raises(SystemExit) as exc:
        tune.main(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert calls == [] and not (tmp_path / "study.db").exists()


def test_duplicate_seeds_and_unbuildable_env_fail_fast(tmp_path: Path, monkeypatch, capsys) -> None:
    calls: list = []
    monkeypatch.setattr(weights_study, "train_and_evaluate", _fake_success(calls))
    with pytest.raises(SystemExit):
        tune.main(_argv(tmp_path, "--seeds", "1", "1"))
    assert "distinct" in capsys.readouterr().err
    # Passes argument checks but the generator rejects it: caught by the env reset before any training.
    bad_env = _argv(tmp_path)
    bad_env[bad_env.index("--env-kwargs") + 1] = json.dumps({"scenario_kwargs": {"route_length": -5.0}})
    with pytest.raises(SystemExit, match="could not create"):
        tune.main(bad_env)
    assert calls == [] and not (tmp_path / "study.db").exists()


def test_tune_config_validation_names_fields() -> None:
    with pytest.raises(ValueError, match=r"TuneConfig\.n_timesteps"):
        weights_study.TuneConfig("ColregsCrossing-v0", (0,), 0, 1)
    with pytest.raises(ValueError, match=r"TuneConfig\.seeds"):
        weights_study.TuneConfig("ColregsCrossing-v0", (), 10, 1)
    with pytest.raises(ValueError, match=r"TuneConfig\.env_kwargs"):
        weights_study.TuneConfig("ColregsCrossing-v0", (0,), 10, 1, env_kwargs={"x": object()})
    cfg = weights_study.TuneConfig("ColregsCrossing-v0", (2, 0), 10, 3, env_kwargs={"case": None})
    assert cfg.to_dict() == json.loads(json.dumps(cfg.to_dict())) and cfg.to_dict()["seeds"] == [2, 0]


def test_grid_sampler_visits_every_grid_point_once_across_resumes(tmp_path: Path, monkeypatch) -> None:
    import itertools

    calls: list = []
    monkeypatch.setattr(weights_study, "train_and_evaluate", _fake_success(calls))
    grid = {"alpha": (1.0, 1.5, 2.0), "beta": (0.5, 1.0), "gamma": (0.3,)}
    flags = [x for k, v in grid.items() for x in (f"--grid-{k}", *map(str, v))]
    tune.main(_argv(tmp_path, *flags, trials=2))
    # A different --sampler-seed on resume must not reshuffle the grid of a running study.
    tune.main(_argv(tmp_path, *flags, "--sampler-seed", "5", trials=30))
    study = _load(tmp_path)
    visited = [(t.params["alpha"], t.params["beta"], t.params["gamma"]) for t in study.trials]
    expected = set(itertools.product(*grid.values()))
    assert len(visited) == len(expected) == 6 and set(visited) == expected
    assert [w for w, _ in calls] == [dict(zip(("alpha", "beta", "gamma"), v)) for v in visited]


def _heartbeat_failed_study() -> tuple[optuna.Study, dict]:
    """Two grid points: (1, 1, 0.1) finished, (2, 1, 0.1) failed by the heartbeat and not yet re-queued."""
    dists = {k: optuna.distributions.FloatDistribution(0.0, 10.0) for k in ("alpha", "beta", "gamma")}
    study = optuna.create_study(direction="maximize")
    study.add_trial(optuna.create_trial(state=optuna.trial.TrialState.COMPLETE, value=1.0,
                                        params={"alpha": 1.0, "beta": 1.0, "gamma": 0.1}, distributions=dists))
    study.add_trial(optuna.create_trial(state=optuna.trial.TrialState.FAIL,
                                        params={"alpha": 2.0, "beta": 1.0, "gamma": 0.1}, distributions=dists))
    return study, dists


def test_a_heartbeat_failure_waits_for_its_retry_instead_of_sampling(monkeypatch) -> None:
    """fail_stale_trials sets FAIL before it adds the retry; a worker looking in between must wait for the retry,
    not sample a fresh trial for the freed point (which would leave the retry a duplicate)."""
    from sb3_colregs.training import optuna_study

    study, dists = _heartbeat_failed_study()
    assert optuna_study._retry_pending(study.trials[1], study.trials)
    assert not optuna_study._retry_pending(study.trials[0], study.trials)  # complete
    sleeps = []

    def other_worker_adds_the_retry(seconds: float) -> None:
        sleeps.append(seconds)
        if len(study.trials) == 2:
            study.add_trial(optuna.create_trial(state=optuna.trial.TrialState.WAITING, params=study.trials[1].params,
                                                distributions=dists, system_attrs={"failed_trial": 1}))

    monkeypatch.setattr(optuna_study.time, "sleep", other_worker_adds_the_retry)
    ran = []

    def objective(trial: optuna.Trial) -> float:
        ran.append((trial.number, {k: trial.suggest_float(k, 0.0, 10.0) for k in ("alpha", "beta", "gamma")}))
        return 2.0

    optuna_study._work(study, objective, 2)
    assert sleeps, "the worker sampled instead of waiting for the retry"
    assert ran == [(2, {"alpha": 2.0, "beta": 1.0, "gamma": 0.1})]
    assert study.trials[2].system_attrs["failed_trial"] == 1
    assert not optuna_study._retry_pending(study.trials[1], study.trials)  # retried now


def test_retry_pending_ends_for_errors_retries_and_old_failures() -> None:
    from sb3_colregs.training import optuna_study

    study, _ = _heartbeat_failed_study()
    failed = study.trials[1]
    with_error = optuna.trial.FrozenTrial(**{**_frozen_kwargs(failed), "user_attrs": {"error": "ValueError: x"}})
    a_retry = optuna.trial.FrozenTrial(**{**_frozen_kwargs(failed), "system_attrs": {"failed_trial": 0}})
    old = optuna.trial.FrozenTrial(**{**_frozen_kwargs(failed), "datetime_complete": failed.datetime_complete
                                      - datetime.timedelta(seconds=optuna_study.RETRY_GAP_S + 1)})
    for trial in (with_error, a_retry, old):
        assert not optuna_study._retry_pending(trial, study.trials)


def _frozen_kwargs(t: optuna.trial.FrozenTrial) -> dict:
    return {"number": t.number, "state": t.state, "value": t.value, "datetime_start": t.datetime_start,
            "datetime_complete": t.datetime_complete, "params": t.params, "distributions": t.distributions,
            "user_attrs": t.user_attrs, "system_attrs": t.system_attrs, "intermediate_values": t.intermediate_values,
            "trial_id": t._trial_id}


def test_trial_weights_keep_the_users_other_reward_settings() -> None:
    """A study over α, β, γ must not drop e.g. ``compliance="rules"`` given in ``--env-kwargs``."""
    from sb3_colregs.envs.reward import RewardConfig

    w = {"alpha": 2.0, "beta": 0.5, "gamma": 0.1}
    for base in ({"compliance": "rules", "c_energy": 0.3}, RewardConfig(compliance="rules", c_energy=0.3)):
        r = weights_study.weighted_reward(base, w)
        assert (r.alpha, r.beta, r.gamma, r.compliance, r.c_energy) == (2.0, 0.5, 0.1, "rules", 0.3)
    assert weights_study.weighted_reward(None, w) == RewardConfig(**w)


def test_a_retry_whose_point_is_done_is_skipped_not_left_waiting() -> None:
    """A worker that finds the budget met still pops a WAITING duplicate of a completed point, and the guard skips
    it (no training), so no run leaves a retry waiting in the study."""
    from sb3_colregs.training import optuna_study

    point = {"alpha": 2.0, "beta": 1.0, "gamma": 0.1}
    dists = {k: optuna.distributions.FloatDistribution(0.0, 10.0) for k in point}
    study = optuna.create_study(direction="maximize")
    study.add_trial(optuna.create_trial(params=point, distributions=dists, value=1.0))
    study.enqueue_trial(point)  # the retry of a killed trial whose point trial 0 completed meanwhile
    ran = []
    optuna_study._work(study, lambda trial: ran.append(trial.number) or 0.0, 1)
    assert ran == []
    states = [(t.number, t.state.name, t.user_attrs.get("skipped")) for t in study.trials]
    assert states == [(0, "COMPLETE", None), (1, "PRUNED", "duplicate of trial 0")]


def test_a_fresh_trial_on_a_point_whose_retry_is_pending_is_the_duplicate() -> None:
    """Another worker may pop the WAITING trial this one meant to take, so that the sampler gives this one the point
    of a heartbeat-failed trial before that trial's retry exists: the guard must skip the fresh trial, which leaves
    the point to the retry (the retry itself then trains)."""
    from sb3_colregs.training import optuna_study

    study, dists = _heartbeat_failed_study()
    freed = {"alpha": 2.0, "beta": 1.0, "gamma": 0.1}
    study.enqueue_trial(freed)  # stands for the sampler's choice: a fresh trial with the freed point
    fresh = study.ask()
    assert {k: fresh.suggest_float(k, 0.0, 10.0) for k in freed} == freed
    reason = optuna_study._skip_reason(study, fresh, 3)
    assert reason == "duplicate of trial 1"
    fresh.set_user_attr("skipped", reason)  # as the worker's guard records a skip, then prunes
    study.tell(fresh, state=optuna.trial.TrialState.PRUNED)
    # Once the retry is in the study the failed trial owns nothing: the retry is not a duplicate.
    study.add_trial(optuna.create_trial(state=optuna.trial.TrialState.WAITING, params=freed, distributions=dists,
                                        system_attrs={"failed_trial": 1, "fixed_params": freed}))
    retry = study.ask()
    assert study._storage.get_trial(retry._trial_id).system_attrs.get("failed_trial") == 1
    assert optuna_study._skip_reason(study, retry, 3) is None


def test_a_duplicate_enqueued_before_the_retry_is_skipped_and_the_retry_trains() -> None:
    """Workers started together each enqueue the grid, so a point can have a WAITING duplicate numbered below the
    retry of its killed trial. Optuna pops the lowest number first; the guard must skip that duplicate so that the
    retry, not a fresh trial, finishes the killed trial's point (the CI failure of stop 18: the retry was pruned)."""
    from sb3_colregs.training import optuna_study

    study, dists = _heartbeat_failed_study()
    freed = {"alpha": 2.0, "beta": 1.0, "gamma": 0.1}
    study.enqueue_trial(freed)  # trial 2: a racing worker's start-up enqueued the point a second time
    study.add_trial(optuna.create_trial(state=optuna.trial.TrialState.WAITING, params=freed, distributions=dists,
                                        system_attrs={"failed_trial": 1}))  # trial 3: Optuna's retry of trial 1
    ran = []

    def objective(trial: optuna.Trial) -> float:
        ran.append(trial.number)
        return {k: trial.suggest_float(k, 0.0, 10.0) for k in freed}["alpha"]

    optuna_study._work(study, objective, 2)
    assert ran == [3]
    states = [(t.number, t.state.name, t.user_attrs.get("skipped")) for t in study.trials]
    assert states == [(0, "COMPLETE", None), (1, "FAIL", None),
                      (2, "PRUNED", "duplicate of trial 3 (the retry of trial 1)"), (3, "COMPLETE", None)]


def test_a_trial_killed_between_its_suggestions_keeps_its_whole_point_for_the_retry() -> None:
    """The CI failure after the first fix: the worker was killed after suggesting alpha only, so the failed trial and
    Optuna's retry (which copies the params and the system attributes) had partial params; the point must come from
    the enqueued ``fixed_params``, or a duplicate trains the point and the retry is pruned."""
    from sb3_colregs.training import optuna_study

    point = {"alpha": 2.0, "beta": 1.0, "gamma": 0.1}
    dists = {k: optuna.distributions.FloatDistribution(0.0, 10.0) for k in point}
    study = optuna.create_study(direction="maximize")
    study.add_trial(optuna.create_trial(state=optuna.trial.TrialState.COMPLETE, value=1.0,
                                        params={"alpha": 1.0, "beta": 1.0, "gamma": 0.1}, distributions=dists))
    partial = {"alpha": 2.0}
    study.add_trial(optuna.create_trial(state=optuna.trial.TrialState.FAIL, params=partial,
                                        distributions={"alpha": dists["alpha"]},
                                        system_attrs={"fixed_params": point}))  # trial 1, killed mid-suggestion
    assert optuna_study._point_key(study.trials[1]) == optuna_study._key(point)
    study.enqueue_trial(point)  # trial 2: a racing worker's duplicate, popped first
    study.add_trial(optuna.create_trial(  # trial 3: what RetryHeartbeatStaleTrialCallback adds
        state=optuna.trial.TrialState.WAITING, params=partial, distributions={"alpha": dists["alpha"]},
        system_attrs={"failed_trial": 1, "retry_history": [1], "fixed_params": point}))
    ran = []

    def objective(trial: optuna.Trial) -> float:
        ran.append((trial.number, {k: trial.suggest_float(k, 0.0, 10.0) for k in point}))
        return 1.0

    optuna_study._work(study, objective, 2)
    assert ran == [(3, point)]  # the retry trains, with the killed trial's whole point
    assert study.trials[2].state == optuna.trial.TrialState.PRUNED and "duplicate" in study.trials[2].user_attrs[
        "skipped"]


def test_a_trial_interrupted_between_its_suggestions_is_requeued_with_its_whole_point() -> None:
    """SIGTERM can land after ``alpha`` was suggested and before ``beta``: the re-queued trial must carry the
    enqueued grid point, not the partial params (the sampler would fill the rest with another point)."""
    from sb3_colregs.training import optuna_study

    point = {"alpha": 2.0, "beta": 1.0, "gamma": 0.1}
    dists = {k: optuna.distributions.FloatDistribution(0.0, 10.0) for k in point}
    study = optuna.create_study(direction="maximize")
    study.add_trial(optuna.create_trial(state=optuna.trial.TrialState.FAIL, params={"alpha": 2.0},
                                        distributions={"alpha": dists["alpha"]}, user_attrs={"interrupted": True},
                                        system_attrs={"fixed_params": point}))
    assert optuna_study._requeue_interrupted(study) == [0]
    retry = study.trials[1]
    assert retry.state == optuna.trial.TrialState.WAITING and retry.user_attrs["retry_of"] == 0
    assert retry.system_attrs["fixed_params"] == point
    assert optuna_study._requeue_interrupted(study) == []  # once only
