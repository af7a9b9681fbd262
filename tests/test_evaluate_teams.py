"""``python -m sb3_colregs.evaluate`` on team tasks: files, counts against the per-episode records, Wilson intervals
and the degradation rate by hand, bad names before any episode, crash handling, the episode picture against a
replay of the episode (tiny 2 v 2 area defense: 3-frame windows, attackers 700–800 m from the zone centre)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from sb3_colregs import evaluate, evaluate_team
from sb3_colregs.evaluation import team_plots, team_runner
from sb3_colregs.evaluation.runner import episode_seed
from sb3_colregs.evaluation.team_aggregate import team_cell, team_degradation, team_summary
from sb3_colregs.evaluation.team_runner import team_episode_record
from sb3_colregs.teams import make_heuristic, make_team_env

ENV = "ColregsAreaDefense2v2-v0"
KW = dict(window=3, max_vessels=6, attacker_range=[700.0, 800.0], defender_range=[1500.0, 1600.0], time_limit=60.0)
OPTS = [x for k, v in KW.items() for x in ("--opt", f"{k}={v}")]
Z = 1.959963984540054


def _run(tmp_path, *argv, name="out"):
    out = tmp_path / name
    code = evaluate.main(["--env", ENV, *OPTS, *argv, "--out", str(out), "--no-progress"])
    return code, out


def _jsonl(out):
    return [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]


def test_cli_writes_the_files_and_the_tables_count_the_records(tmp_path):
    code, out = _run(tmp_path, "--controller", "random", "--controller", "zone_guard", "--opponents", "direct_rush",
                     "--held-out", "hold_course", "--episodes", "3", "--seeds", "4", "--episode-plots", "1")
    assert code == 0
    for name in ("episodes.jsonl", "results.json", "results.md", "results.csv", "episodes.csv", "win_rates.png"):
        assert (out / name).stat().st_size > 0, name
    assert (out / "win_rates.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    pictures = sorted(p.name for p in (out / "episodes").glob("*.png"))
    assert pictures == sorted(f"{a}_vs_{b}_seed4_ep0.png" for a in ("random", "zone_guard")
                              for b in ("direct_rush", "hold_course"))
    records = _jsonl(out)
    doc = json.loads((out / "results.json").read_text())
    assert doc["episodes"] == records  # the lines written as the episodes ended are the whole run
    assert [(r["learner"], r["opponent"]) for r in records] == [
        (a, b) for a in ("random", "zone_guard") for b in ("direct_rush", "hold_course") for _ in range(3)]
    # Every learner meets every opponent on the same layouts.
    assert {r["reset_seed"] for r in records if r["episode"] == 1} == {episode_seed(4, 1)}
    md = (out / "results.md").read_text()
    rows = {(r["learner"], r["opponent"]): r for r in csv.DictReader((out / "results.csv").open())}
    for learner in ("random", "zone_guard"):
        for opp in ("direct_rush", "hold_course"):
            eps = [r for r in records if (r["learner"], r["opponent"]) == (learner, opp)]
            cell = doc["summary"][learner][opp]
            counts = {o: sum(r["outcome"] == o for r in eps) for o in ("win", "loss", "draw")}
            assert {o: cell[o]["k"] for o in counts} == counts and cell["n"] == 3
            assert {o: int(rows[(learner, opp)][f"{o}_k"]) for o in counts} == counts
            assert sum(cell["reasons"].values()) == 3
            assert cell["reasons"].get("time_limit", 0) == sum(r["reason"] == "time_limit" for r in eps)
            assert cell["collisions"]["team_neutral"] == sum(r["neutral_collisions"] for r in eps)
            assert cell["compliance"]["n_encounters"] == sum(r["n_encounters"] for r in eps)
            assert cell["energy_mj"]["mean"] == pytest.approx(np.mean([r["energy_mj"] for r in eps]))
            assert cell["duration_s"]["mean"] == pytest.approx(np.mean([r["duration_s"] for r in eps]))
            k = counts["win"]
            lo, hi = _wilson_by_hand(k, 3)
            label = opp + (" (held out)" if opp == "hold_course" else "")
            assert f"| {learner} | {label} | 3 | {100 * k / 3:.0f} [{100 * lo:.1f}, {100 * hi:.1f}] |" in md
        wins = {o: sum(r["outcome"] == "win" for r in records if (r["learner"], r["opponent"]) == (learner, o))
                for o in ("direct_rush", "hold_course")}
        d = doc["degradation"][learner]
        assert d["drop"] == pytest.approx((wins["direct_rush"] - wins["hold_course"]) / 3)
        assert d["seen"] == ["direct_rush"] and d["unseen"] == ["hold_course"]
    assert doc["settings"]["held_out"] == ["hold_course"] and doc["command"][:3] == ["python", "-m",
                                                                                      "sb3_colregs.evaluate"]


def _wilson_by_hand(k, n):
    """The Wilson score interval written out (the test's own copy of the closed form, checked below on tabulated
    values)."""
    p, z2 = k / n, Z * Z
    centre, half = p + z2 / (2 * n), Z * np.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    return max(0.0, (centre - half) / (1 + z2 / n)), min(1.0, (centre + half) / (1 + z2 / n))


def _rec(learner, opponent, outcome, **kw):
    base = {"learner": learner, "opponent": opponent, "status": "ok", "outcome": outcome, "reason": "r",
            "team_collisions": 0, "neutral_collisions": 0, "collisions": 0, "opponent_neutral_collisions": 0,
            "n_encounters": 0, "n_compliant": 0, "energy_mj": 1.0, "duration_s": 10.0, "steps": 10,
            "episode_return": 0.0, "decision_ms_mean": 1.0}
    return {**base, **kw}


def test_wilson_interval_of_a_cell_against_hand_computation():
    # 3 wins of 10: p = 0.3, z² = 3.8415; centre 0.3 + 0.19207, half 1.96 · √(0.021 + 0.0096037) = 0.34288,
    # divided by 1 + 0.38415: [0.10779, 0.60322] (the tabulated Wilson interval of 3 / 10).
    recs = [_rec("L", "A", "win") for _ in range(3)] + [_rec("L", "A", "loss") for _ in range(7)]
    recs.append({"learner": "L", "opponent": "A", "status": "error", "error": "boom"})
    cell = team_cell(recs)
    assert cell["n"] == 10 and cell["n_failed"] == 1
    assert cell["win"]["ci95"] == pytest.approx([0.10779, 0.60322], abs=2e-5)
    assert _wilson_by_hand(3, 10) == pytest.approx((0.10779, 0.60322), abs=2e-5)
    # No draw in 10: the lower end is 0 and the upper z² / (n + z²) = 3.8415 / 13.8415.
    assert cell["draw"]["ci95"] == pytest.approx([0.0, 3.841459 / 13.841459], abs=1e-6)
    assert cell["loss"]["rate"] == pytest.approx(0.7)


def test_collisions_and_compliance_pool_by_hand():
    per_ship = [{"collisions": 1, "neutral_collisions": 1}, {"collisions": 2, "neutral_collisions": 1},
                {"collisions": 1, "neutral_collisions": 0}]
    m = {"task": "area_defense", "learning_team": "blue", "outcome": "loss", "reason": "neutral_collision",
         "win": False, "loss": True, "draw": False, "duration_s": 12.0, "n_team": 3, "team_lost": 3,
         "opponents_out": 0, "collisions": 3, "neutral_collisions": 2, "opponent_neutral_collisions": 0,
         "groundings": 0, "n_encounters": 4, "n_compliant": 1, "compliance_rate": 0.25, "compliance_score": 0.5,
         "energy_mj": 3.0, "episode_return": -5.0, "per_ship": per_ship}
    r = team_episode_record(m)
    # Ship 0 hit only a neutral, ship 1 a neutral and a team ship in the same step, ship 2 only a team ship.
    assert (r["team_collisions"], r["neutral_collisions"], r["collisions"]) == (2, 2, 3)
    cell = team_cell([_rec("L", "A", "win", n_encounters=4, n_compliant=1, team_collisions=2, collisions=3),
                      _rec("L", "A", "win", n_encounters=6, n_compliant=6, energy_mj=3.0)])
    # Pooled over encounters (7 / 10), not the mean of the episode rates (0.625).
    assert cell["compliance"]["rate"] == pytest.approx(0.7)
    assert cell["collisions"]["team_team"] == 2 and cell["collisions"]["episodes"] == 1
    assert cell["energy_mj"] == pytest.approx({"mean": 2.0, "std": np.sqrt(2.0)})


def test_strategy_degradation_by_hand():
    recs = ([_rec("L", "a", "win")] * 8 + [_rec("L", "a", "loss")] * 2 + [_rec("L", "b", "win")] * 4
            + [_rec("L", "b", "draw")] * 6 + [_rec("L", "held", "win")] * 3 + [_rec("L", "held", "loss")] * 17)
    d = team_degradation(team_summary(recs), ["held"])["L"]
    # Seen: 12 wins in 20 = 0.6; held out: 3 in 20 = 0.15; drop 0.45 points, 75 % of the seen rate.
    assert d["seen"] == ["a", "b"] and d["unseen"] == ["held"]
    assert (d["seen_win_rate"], d["unseen_win_rate"]) == pytest.approx((0.6, 0.15))
    assert (d["drop"], d["relative"]) == pytest.approx((0.45, 0.75))
    # Wilson of 12 / 20: centre 0.6 + 0.096036, half 1.96 · √(0.012 + 0.0024009) = 0.235203, over 1.192073.
    assert d["seen_ci95"] == pytest.approx([0.386581, 0.781193], abs=2e-6)
    assert team_degradation(team_summary(recs), []) == {}


@pytest.mark.parametrize(("argv", "message"), [
    (["--controller", "random", "--opponents", "nosuch"], "unknown opponent 'nosuch' (is not a heuristic)"),
    (["--controller", "random", "--opponents", "zone_guard"], "unknown opponent 'zone_guard' (plays the other side)"),
    (["--controller", "random", "--opponents", "direct_rush", "direct_rush"], "--opponents has duplicates"),
    (["--controller", "orca", "--opponents", "direct_rush"], "'orca' is a single-ship controller"),
    (["--controller", "direct_rush", "--opponents", "split_rush"], "does not play the learning (blue) side"),
    (["--controller", "nope/missing.zip", "--opponents", "direct_rush"], "model file not found"),
    (["--controller", "tesac", "--opponents", "direct_rush"], "1 tesac/sac --controller but 0 --model"),
    (["--controller", "random", "--opponents", "direct_rush", "--held-out", "direct_rush"], "every opponent"),
    (["--controller", "random", "--cases", "3"], "--cases is only valid with a single-ship env"),
    (["--controller", "random", "--opt", "no_such_option=1"], "could not build the team env"),
    (["--controller", "random", "--episodes", "0"], "--episodes must be >= 1"),
])
def test_bad_input_fails_before_any_episode(argv, message, tmp_path, capsys, monkeypatch):
    def no_episode(*args, **kwargs):
        raise AssertionError("an episode ran")

    monkeypatch.setattr(team_runner, "play_team_episode", no_episode)
    with pytest.raises(SystemExit) as exc:
        _run(tmp_path, *argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_team_flags_on_a_single_ship_env_are_refused(tmp_path, capsys):
    with pytest.raises(SystemExit):
        evaluate.main(["--controller", "orca", "--opponents", "direct_rush", "--out", str(tmp_path / "o")])
    assert "--opponents and --held-out are for team envs" in capsys.readouterr().err


def test_a_model_of_the_other_observation_layout_is_refused(tmp_path, capsys):
    from sb3_colregs.pretrained import checkpoint_path

    zip_ = str(checkpoint_path("tesac_area_defense_2v2_cpu"))  # trained on observation="keys"
    with pytest.raises(SystemExit):
        evaluate.main(["--env", ENV, "--controller", zip_, "--opponents", "direct_rush", "--out",
                       str(tmp_path / "o")])
    assert "observation space" in capsys.readouterr().err and not (tmp_path / "o").exists()


def test_a_crashing_episode_is_reported_and_the_others_kept(tmp_path, monkeypatch, capsys):
    bad = episode_seed(0, 1)
    real = team_runner.play_team_episode

    def flaky(env, learner, reset_seed, rng, max_steps):
        if reset_seed == bad:
            raise RuntimeError("injected failure")
        return real(env, learner, reset_seed, rng, max_steps)

    monkeypatch.setattr(team_runner, "play_team_episode", flaky)
    code, out = _run(tmp_path, "--controller", "random", "--opponents", "direct_rush", "--episodes", "3",
                     "--seeds", "0", "--no-plots")
    assert code == 1
    assert "injected failure" in capsys.readouterr().out
    assert [r["status"] for r in _jsonl(out)] == ["ok", "error", "ok"]
    doc = json.loads((out / "results.json").read_text())
    assert doc["failures"][0]["reset_seed"] == bad
    cell = doc["summary"]["random"]["direct_rush"]
    assert cell["n"] == 2 and cell["n_failed"] == 1


def test_the_picture_draws_the_replayed_episode(tmp_path, monkeypatch):
    figures = []
    real = team_plots.team_plot.plot_team_episode

    def keep(env, **kwargs):
        figures.append(real(env, **kwargs))
        return figures[-1]

    monkeypatch.setattr(team_plots.team_plot, "plot_team_episode", keep)
    code, out = _run(tmp_path, "--controller", "zone_guard", "--opponents", "split_rush", "--episodes", "1",
                     "--seeds", "2", "--episode-plots", "1")
    assert code == 0 and len(figures) == 1
    (record,) = _jsonl(out)
    png = out / "episodes" / "zone_guard_vs_split_rush_seed2_ep0.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # Replay the episode by hand from its reset seed (the learner's generator is seeded with it too) and record
    # every ship's position after the reset and after each step.
    env = make_team_env(ENV, opponent="split_rush", **KW)
    blue = make_heuristic("zone_guard")
    rng = np.random.default_rng(record["reset_seed"])
    env.reset(seed=record["reset_seed"])
    blue.reset(env.team_view("blue"), rng)
    positions = [env.world.fleet.position.copy()]
    while env.agents:
        env.step(blue.act(env.team_view("blue"), rng))
        positions.append(env.world.fleet.position.copy())
    pos = np.asarray(positions) / 1000.0
    assert env.outcome() == record["outcome"] and len(positions) - 1 == record["steps"]
    ax = figures[0].axes[0]
    lines = {ln.get_gid(): ln for ln in ax.get_lines() if ln.get_gid()}
    names = {"defender_0": 0, "defender_1": 1, "attacker_0": 2, "attacker_1": 3}
    names.update({f"neutral_{k}": r for k, r in enumerate(env.layout.neutrals)})
    assert set(lines) == {f"track_{n}" for n in names}
    for name, r in names.items():
        ln = lines[f"track_{name}"]
        assert np.allclose(ln.get_xdata(), pos[:, r, 1]) and np.allclose(ln.get_ydata(), pos[:, r, 0]), name
    title = ax.get_title()
    assert "zone_guard v split_rush, seed 2, episode 0" in title
    assert f"{record['outcome']} ({record['reason']})" in title


def test_a_model_learner_plays_as_in_a_replay(tmp_path):
    from sb3_colregs.pretrained import checkpoint_path
    from sb3_colregs.teams_training import SnapshotPolicy

    zip_ = str(checkpoint_path("tesac_area_defense_2v2_cpu"))
    kw = dict(observation="keys", attacker_range=[700.0, 800.0], time_limit=20.0)
    opts = [x for k, v in kw.items() for x in ("--opt", f"{k}={v}")]
    out = tmp_path / "out"
    code = evaluate.main(["--env", ENV, *opts, "--controller", "tesac", "--model", zip_, "--opponents",
                          "direct_rush", "--episodes", "1", "--seeds", "0", "--no-plots", "--out", str(out),
                          "--no-progress"])
    assert code == 0
    (record,) = _jsonl(out)
    assert record["learner"] == "tesac_area_defense_2v2_cpu"
    env = make_team_env(ENV, opponent="direct_rush", **kw)
    policy = SnapshotPolicy.load(zip_)
    env.reset(seed=record["reset_seed"])
    info = {}
    while env.agents:
        _, _, _, _, infos = env.step(policy.act(env.team_view("blue"), np.random.default_rng(0)))
        info = infos["defender_0"]["episode_metrics"] if not env.agents else info
    assert record["outcome"] == info["outcome"] and record["duration_s"] == info["duration_s"]
    assert record["energy_mj"] == pytest.approx(info["energy_mj"], rel=1e-12)


def test_the_legacy_evaluate_team_command_still_writes_its_json(tmp_path):
    out = tmp_path / "r.json"
    evaluate_team.main(["--task", ENV, "--learner", "random", "--opponents", "direct_rush", "--episodes", "2",
                        "--seed", "5", "--env-kwargs", json.dumps(KW), "--out", str(out)])
    res = json.loads(out.read_text())["results"]["random"]["direct_rush"]
    assert res["n"] == 2 and sum(res[o]["k"] for o in ("win", "loss", "draw")) == 2
    assert [res["outcomes"].count(o) for o in ("win", "loss", "draw")] == [res[o]["k"] for o in ("win", "loss",
                                                                                                "draw")]
