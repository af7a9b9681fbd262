"""Team training with SB3, part 2: the pool callback, nemeses, the team curriculum, the evaluation (tiny layouts)."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from test_team_training import KW, NO_LEARNING, SIZES, Recorder

from sb3_colregs.teams import make_team_env
from sb3_colregs.teams.heuristics import HoldCourse
from sb3_colregs.teams.metrics import wilson_interval
from sb3_colregs.teams.pool import AdversaryPool
from sb3_colregs.teams_training import (
    AdversaryPoolCallback,
    RandomTeamPolicy,
    SnapshotPolicy,
    TeamCurriculumCallback,
    evaluate_team,
    strategy_degradation,
    team_phases,
    team_sac_kwargs,
    team_vec_env,
    train_nemesis,
    train_team_curriculum,
)
from sb3_colregs.teams_training import recipe as recipe_module
from sb3_colregs.tesac import TESAC


def test_pool_callback_picks_records_logs_and_snapshots(tmp_path):
    pool = AdversaryPool(tmp_path / "pool", seed=5)
    pool.add_heuristic("direct_rush", "red")
    pool.add_heuristic("evasive", "red")
    venv = team_vec_env("area_defense", 1, seed=0, **SIZES, **KW)
    rec = Recorder(venv)
    cb = AdversaryPoolCallback(pool, snapshot_freq=200)
    cb.attach(venv)
    model = TESAC("MultiInputPolicy", rec, seed=0, **team_sac_kwargs("cpu", **NO_LEARNING))
    model.learn(2 * 150, callback=cb, log_interval=10**6)
    episodes = [(s["infos"][0]["episode_opponent"], s["infos"][0]["outcome"]) for s in rec.steps if s["dones"][0]]
    assert len(episodes) >= 2
    # The same picks and records replayed on a fresh pool: a pick at each reset (the next episode's pick comes in
    # the step that ends an episode, before its result is recorded).
    replay = AdversaryPool(seed=5)
    replay.add_heuristic("direct_rush", "red")
    replay.add_heuristic("evasive", "red")
    assert replay.pick("red") == episodes[0][0]
    for i, (name, outcome) in enumerate(episodes):
        nxt = replay.pick("red")
        replay.record(name, outcome)
        if i + 1 < len(episodes):
            assert nxt == episodes[i + 1][0]
    for name in ("direct_rush", "evasive"):
        assert pool.members[name].recent == replay.members[name].recent
        if pool.members[name].games:
            assert model.logger.name_to_value[f"pool/win_rate/{name}"] == pool.members[name].win_rate
    logged = {k[len("pool/prob/"):]: v for k, v in model.logger.name_to_value.items() if k.startswith("pool/prob/")}
    assert set(logged) <= set(pool.names) and sum(logged.values()) == pytest.approx(1.0)
    # The snapshot at 200 steps is a member on disk, and the manifest on disk is the pool.
    assert "snapshot_200" in pool and (tmp_path / "pool" / "snapshot_200.zip").is_file()
    loaded = AdversaryPool.load(tmp_path / "pool")
    assert loaded.names == pool.names and loaded.win_rates() == pool.win_rates()
    assert isinstance(loaded.policy("snapshot_200", SnapshotPolicy.load), SnapshotPolicy)


def test_nemesis_is_a_trained_best_response_in_the_pool(tmp_path):
    venv = team_vec_env("area_defense", 1, seed=0, **SIZES, **KW)
    learner = TESAC("MultiInputPolicy", venv, seed=0, **team_sac_kwargs("cpu", **NO_LEARNING))
    learner.save(tmp_path / "learner.zip")
    small = dict(learning_starts=10, batch_size=8, buffer_size=1000)
    nemesis = train_nemesis(tmp_path / "learner.zip", tmp_path / "nemesis.zip", "area_defense", 40,
                            env_kwargs={**SIZES, **KW}, sac_overrides=small)
    env = nemesis.get_env().team_envs[0].unwrapped
    assert env.learning_team == "red" and isinstance(env.opponent, SnapshotPolicy)
    assert nemesis.num_timesteps == 40 and nemesis._n_updates > 0
    # Through the callback: a nemesis member of the opponent's side whose policy plays red.
    pool = AdversaryPool(tmp_path / "pool", seed=0)
    pool.add_heuristic("direct_rush", "red")
    fn = functools.partial(train_nemesis, task="area_defense", total_timesteps=20, env_kwargs={**SIZES, **KW},
                           sac_overrides=small)
    cb = AdversaryPoolCallback(pool, nemesis_freq=20, nemesis_fn=fn)
    cb.attach(venv)
    learner.learn(20, callback=cb)
    member = pool.members["nemesis_20"]
    assert member.kind == "nemesis" and member.side == "red"
    assert not (tmp_path / "pool" / "learner_20.zip").exists()
    game = make_team_env("area_defense", opponent=pool.policy("nemesis_20", SnapshotPolicy.load), **SIZES, **KW)
    game.reset(seed=0)
    game.step({a: np.zeros(2) for a in game.agents})
    assert game.world.time == 1.0


class _Scripted(TeamCurriculumCallback):
    """The team curriculum with a stub evaluation (a scripted sequence of results)."""

    def __init__(self, results, **kw):
        super().__init__(**kw)
        self.results = list(results)

    def evaluate(self):
        return self.results.pop(0) if self.results else {"win_rate": 0.0, "collision_rate": 1.0}


def test_team_curriculum_advances_2_3_4_on_a_faked_criterion(tmp_path, monkeypatch):
    built = []
    original = recipe_module._phase_env

    def spy(curriculum, *args, **kwargs):
        venv = original(curriculum, *args, **kwargs)
        built.append((curriculum.phase.name, venv))
        return venv

    monkeypatch.setattr(recipe_module, "_phase_env", spy)
    results = [{"collision_rate": 0.0, "win_rate": 0.0},  # phase 2 met (< 2 %)
               {"win_rate": 0.5},  # phase 3 not met (<= 80 %)
               {"win_rate": 0.9}]  # phase 3 met
    cur = _Scripted(results, phases=team_phases("area_defense"), eval_freq=10, verbose=0)
    model = train_team_curriculum(tmp_path, 2 * 10 + 2 * 20 + 5 * 10, cur, ["direct_rush"], env_kwargs=KW,
                                  sac_overrides=NO_LEARNING)
    assert [r["phase"] for r in cur.history][:3] == ["phase2_traffic", "phase3_2v2", "phase3_2v2"]
    assert [r["advanced_to"] for r in cur.history][:3] == ["phase3_2v2", None, "phase4_full"]
    assert cur.phase.name == "phase4_full"
    assert [name for name, _ in built] == ["phase2_traffic", "phase3_2v2", "phase4_full"]
    sizes = [(v.team_envs[0].unwrapped.params.n_blue, v.team_envs[0].unwrapped.params.n_red) for _, v in built]
    assert sizes == [(2, 2), (2, 2), (5, 5)]
    assert isinstance(built[0][1].team_envs[0].unwrapped.opponent, HoldCourse)
    assert isinstance(built[1][1].team_envs[0].source, AdversaryPoolCallback)
    assert model.get_env().num_envs == 5 and model.replay_buffer.n_envs == 5 and model.n_envs == 5
    assert model.num_timesteps >= 2 * 10 + 2 * 20 + 5 * 10
    assert model.replay_buffer.pos > 0  # phase 4 trains on its own fresh buffer


def test_evaluate_team_counts_and_intervals():
    kw = dict(time_limit=30.0, **SIZES, **KW)  # hold_course never breaches: its episodes end at the time limit
    a = evaluate_team(RandomTeamPolicy(3), "area_defense", ["direct_rush", "hold_course"], 3, seed=7, **kw)
    b = evaluate_team(RandomTeamPolicy(3), "area_defense", ["direct_rush", "hold_course"], 3, seed=7, **kw)
    assert a == b  # seeded: repeats exactly
    for res in a.values():
        assert res["n"] == 3 and sum(res[o]["k"] for o in ("win", "loss", "draw")) == 3
        assert sum(res["reasons"].values()) == 3
        assert [res["outcomes"].count(o) for o in ("win", "loss", "draw")] == [res[o]["k"] for o in ("win", "loss",
                                                                                                    "draw")]
        for o in ("win", "loss", "draw"):
            assert res[o]["ci95"] == list(wilson_interval(res[o]["k"], 3))
    with pytest.raises(ValueError, match="n_episodes"):
        evaluate_team(RandomTeamPolicy(), "area_defense", ["direct_rush"], 0)


def test_strategy_degradation_by_hand():
    def res(k, n):
        return {"n": n, "win": {"k": k}}

    results = {"a": res(8, 10), "b": res(4, 10), "held": res(3, 20)}
    d = strategy_degradation(results, ["a", "b"], ["held"])
    # Seen: 12 / 20 = 0.6; unseen 3 / 20 = 0.15; drop 0.45 = 75 % of 0.6.
    assert d == pytest.approx({"seen_win_rate": 0.6, "unseen_win_rate": 0.15, "drop": 0.45, "relative": 0.75})
    with pytest.raises(ValueError, match="unseen"):
        strategy_degradation(results, ["a"], ["nobody"])
