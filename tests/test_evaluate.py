"""Evaluation harness: aggregation against hand computations, outputs, bad input, crash handling, end-to-end runs."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from sb3_colregs import evaluate
from sb3_colregs.control import ORCAController
from sb3_colregs.evaluation import aggregate, episode_seed, mean_std, per_case
from sb3_colregs.evaluation.outputs import (
    write_episodes_csv,
    write_results_json,
    write_summary_csv,
    write_summary_markdown,
)
from sb3_colregs.units import NM

SHORT = "scenario_kwargs={route_length: 1500}"  # a 1.5 km crossing: ~300 steps per episode


def _ep(seed, episode, **kw):
    base = {"controller": "x", "seed": seed, "episode": episode, "case": None, "status": "ok", "success": False,
            "collision": False, "grounding": False, "timeout": False, "n_encounters": 0, "n_compliant": 0}
    return {**base, **kw}


def _fails(**counts):
    return {f"fail_{rule}": counts.get(f"r{rule}", 0) for rule in ("8", "13", "14", "15", "16", "17", "safety")}


RECORDS = [
    _ep(0, 0, success=True, n_encounters=2, n_compliant=1, path_length_m=8000.0, mean_abs_curvature_rad_per_m=1e-4,
        energy_mj=50.0, min_dcpa_m=0.2 * NM, min_range_m=300.0, decision_ms_mean=10.0, n_calls=100,
        decision_ms_p95=20.0, compliance_score=0.8, **_fails(r8=1, r14=1)),
    _ep(0, 1, success=True, n_encounters=3, n_compliant=3, path_length_m=9000.0, mean_abs_curvature_rad_per_m=3e-4,
        energy_mj=70.0, min_dcpa_m=0.1 * NM, min_range_m=100.0, decision_ms_mean=20.0, n_calls=300,
        decision_ms_p95=40.0, compliance_score=1.0, **_fails()),
    _ep(0, 2, collision=True, n_encounters=1, path_length_m=2000.0, mean_abs_curvature_rad_per_m=9e-4,
        energy_mj=10.0, min_dcpa_m=0.0, min_range_m=5.0, decision_ms_mean=30.0, n_calls=100, decision_ms_p95=50.0,
        compliance_score=0.2, **_fails(r17=1, rsafety=1)),
    _ep(1, 0, success=True, n_encounters=2, n_compliant=2, path_length_m=8200.0, mean_abs_curvature_rad_per_m=2e-4,
        energy_mj=55.0, min_dcpa_m=0.3 * NM, min_range_m=400.0, decision_ms_mean=12.0, n_calls=200,
        decision_ms_p95=24.0, compliance_score=0.95, **_fails()),
    _ep(1, 1, grounding=True, path_length_m=1000.0, mean_abs_curvature_rad_per_m=5e-4, energy_mj=5.0,
        min_dcpa_m=None, min_range_m=None, decision_ms_mean=8.0, n_calls=50, decision_ms_p95=10.0,
        compliance_score=None, **_fails()),
    {"controller": "x", "seed": 1, "episode": 2, "case": None, "status": "error", "error": "RuntimeError: boom"},
]


def test_aggregation_matches_hand_computation():
    s = aggregate(RECORDS)["x"]
    assert s["seeds"] == [0, 1] and s["n_episodes"] == 5 and s["n_failed"] == 1
    m = s["metrics"]
    # Seed 0: 2 of 3 succeed, 4 of 6 encounters compliant, path/curvature/energy over the 2 successes,
    # DCPA (0.2 + 0.1 + 0)/3 nm, decision time pooled over 500 calls. Seed 1: the crash is left out and the
    # grounded episode has no targets (no DCPA, no range).
    # Compliance score pooled over encounters: seed 0 (2·0.8 + 3·1.0 + 1·0.2)/6 = 4.8/6, seed 1 2·0.95/2. Rule
    # failures per seed: seed 0 one each of 8, 14, 17 and safety, seed 1 none.
    seed0 = {"success_rate_pct": 200 / 3, "compliance_rate_pct": 400 / 6, "collision_rate_pct": 100 / 3,
             "compliance_score_pct": 480 / 6, "failures_8": 1.0, "failures_14": 1.0, "failures_17": 1.0,
             "failures_safety": 1.0, "failures_13": 0.0,
             "grounding_rate_pct": 0.0, "path_length_km": 8.5, "curvature_1e-3_rad_per_m": 0.2, "energy_mj": 60.0,
             "min_dcpa_nm": 0.1, "min_range_m": 405 / 3, "decision_ms": (1000 + 6000 + 3000) / 500,
             "decision_ms_p95": 110 / 3}
    seed1 = {"success_rate_pct": 50.0, "compliance_rate_pct": 100.0, "collision_rate_pct": 0.0,
             "compliance_score_pct": 95.0, "failures_8": 0.0, "failures_14": 0.0, "failures_17": 0.0,
             "failures_safety": 0.0, "failures_13": 0.0,
             "grounding_rate_pct": 50.0, "path_length_km": 8.2, "curvature_1e-3_rad_per_m": 0.2, "energy_mj": 55.0,
             "min_dcpa_nm": 0.3, "min_range_m": 400.0, "decision_ms": (2400 + 400) / 250, "decision_ms_p95": 17.0}
    for key in seed0:
        a, b = seed0[key], seed1[key]
        assert m[key]["per_seed"] == pytest.approx([a, b]), key
        assert m[key]["mean"] == pytest.approx((a + b) / 2), key
        assert m[key]["std"] == pytest.approx(abs(a - b) / math.sqrt(2)), key  # ddof = 1 with two values
    # Controller totals over the finished episodes.
    assert (s["n_encounters"], s["n_compliant"]) == (8, 6)
    assert s["rule_failures"] == {"8": 1, "13": 0, "14": 1, "15": 0, "16": 0, "17": 1, "safety": 1}


def test_rule_failures_from_the_encounter_list_and_unknown_counts():
    from sb3_colregs.evaluation.aggregate import rule_failures, seed_metrics

    rec = _ep(0, 0, n_encounters=2, encounters=[{"failed_rules": ["8", "14"]}, {"failed_rules": ["8"]}])
    assert rule_failures(rec) == {"8": 2, "13": 0, "14": 1, "15": 0, "16": 0, "17": 0, "safety": 0}
    assert rule_failures(_ep(0, 1)) == dict.fromkeys(("8", "13", "14", "15", "16", "17", "safety"), 0)
    old = _ep(0, 2, n_encounters=1)  # a record from before the counts existed
    assert rule_failures(old) is None
    assert seed_metrics([rec, old])["failures_8"] is None


def test_mean_std_edge_cases():
    assert mean_std([]) == {"mean": None, "std": None, "n": 0, "per_seed": []}
    one = mean_std([3.0, None])
    assert one["mean"] == 3.0 and one["std"] is None and one["n"] == 1 and one["per_seed"] == [3.0, None]
    three = mean_std([1.0, 2.0, 6.0])
    assert three["std"] == pytest.approx(np.std([1.0, 2.0, 6.0], ddof=1))


def test_per_case_pools_seeds():
    recs = [_ep(0, 0, controller="orca", case=3, success=True, n_encounters=1, n_compliant=1, min_range_m=200.0,
                compliance_score=1.0),
            _ep(1, 0, controller="orca", case=3, n_encounters=1, n_compliant=0, min_range_m=100.0,
                compliance_score=0.6),
            _ep(0, 0, controller="orca", case=5, success=True, n_encounters=2, n_compliant=1, min_range_m=50.0,
                compliance_score=0.75)]
    pc = per_case(recs)["orca"]
    assert pc[3] == {"n": 2, "success_rate_pct": 50.0, "compliance_rate_pct": 50.0,
                     "compliance_score_pct": pytest.approx(80.0), "min_range_m": 150.0}
    assert pc[5]["compliance_rate_pct"] == 50.0 and pc[5]["compliance_score_pct"] == 75.0


def test_outputs_are_written_and_parse_back(tmp_path):
    summary = aggregate(RECORDS)
    rows = [dict(r, min_range_per_target_m=[1.0, float("inf")]) for r in RECORDS]
    write_results_json(tmp_path / "results.json", command=["python", "-m", "x"], settings={"episodes": 3},
                       summary=summary, records=rows)
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["summary"]["x"]["metrics"]["energy_mj"]["per_seed"] == [60.0, 55.0]
    assert doc["episodes"][0]["min_range_per_target_m"] == [1.0, None]  # JSON has no inf
    assert doc["failures"] == [{"controller": "x", "seed": 1, "episode": 2, "case": None, "reset_seed": None,
                                "error": "RuntimeError: boom"}]
    assert doc["versions"]["numpy"] == np.__version__
    write_summary_csv(tmp_path / "results.csv", summary)
    with (tmp_path / "results.csv").open() as f:
        table = {r["metric"]: r for r in csv.DictReader(f)}
    assert float(table["path_length_km"]["mean"]) == pytest.approx(8.35)
    assert [float(v) for v in table["energy_mj"]["per_seed"].split(";")] == [60.0, 55.0]
    assert float(table["compliance_score_pct"]["mean"]) == pytest.approx((80.0 + 95.0) / 2)
    assert table["failures_8"]["per_seed"] == "1.0;0.0"
    assert doc["summary"]["x"]["rule_failures"]["safety"] == 1
    write_episodes_csv(tmp_path / "episodes.csv", RECORDS)
    with (tmp_path / "episodes.csv").open() as f:
        eps = list(csv.DictReader(f))
    assert len(eps) == 6 and eps[-1]["status"] == "error" and eps[0]["path_length_m"] == "8000.0"
    assert eps[0]["compliance_score"] == "0.8" and eps[0]["fail_14"] == "1"
    recs = [_ep(0, 0, controller="orca", case=3, success=True, n_encounters=1, n_compliant=1, min_range_m=200.0,
                compliance_score=1.0)]
    write_summary_markdown(tmp_path / "results.md", summary, title="T", per_case=per_case(recs))
    md = (tmp_path / "results.md").read_text().splitlines()
    assert md[0] == "# T"
    assert "| COLREGs compliance rate (%) | 83.3 ± 23.6 |" in md  # seeds 66.7 and 100.0
    assert "| COLREGs compliance score (%, continuous) | 87.5 ± 10.6 |" in md  # seeds 80.0 and 95.0
    assert "| Rule 14 failures (encounters per seed) | 0.5 ± 0.7 |" in md
    assert "| x | 8 | 6 | 1 | 0 | 1 | 0 | 0 | 1 | 1 |" in md  # totals: encounters, compliant, 8 … safety
    assert "| 3 | 100 / 100 / 100 / 200 |" in md


def test_episode_seeds_are_distinct_and_documented():
    seeds = {episode_seed(s, e) for s in range(5) for e in range(100)}
    assert len(seeds) == 500
    assert episode_seed(2, 7) == int(np.random.SeedSequence([2, 7]).generate_state(1)[0])
    assert episode_seed(2, 7, case=4) == int(np.random.SeedSequence([2, 4, 7]).generate_state(1)[0])


@pytest.mark.parametrize(("argv", "message"), [
    (["--controller", "pid"], "unknown controller 'pid'"),
    ([], "at least one --controller"),
    (["--controller", "orca", "--seeds"], "seed list is empty"),
    (["--controller", "orca", "--episodes", "0"], "--episodes must be >= 1"),
    (["--controller", "tesac", "--controller", "orca"], "but 0 --model"),
    (["--controller", "orca", "--model", "a.zip", "--model", "b.zip"], "but 2 --model"),
    (["--controller", "sac", "--model", "nope/missing.zip"], "model file not found"),
    (["--controller", "orca", "--cases", "3"], "--cases is only valid"),
    (["--controller", "orca", "--env", "NoSuchEnv-v9"], "unknown env 'NoSuchEnv-v9'"),
])
def test_bad_input_fails_at_once_with_a_clear_message(argv, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        evaluate.main([*argv, "--out", str(tmp_path / "out")])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # nothing ran


class _FlakyORCA(ORCAController):
    """ORCA that raises in the episode whose env reset seed is ``fail_seed``."""

    def __init__(self, fail_seed: int) -> None:
        super().__init__()
        self.fail_seed = fail_seed

    def act(self, env, obs):
        if env.unwrapped.np_random_seed == self.fail_seed:
            raise RuntimeError("injected failure")
        return super().act(env, obs)


def test_a_crashing_episode_is_reported_and_the_others_kept(tmp_path, monkeypatch, capsys):
    bad = episode_seed(1, 0)
    monkeypatch.setattr(evaluate, "load_controller", lambda kind, model, env: _FlakyORCA(bad))
    out = tmp_path / "out"
    code = evaluate.main(["--controller", "orca", "--opt", SHORT, "--episodes", "1", "--seeds", "0", "1", "2",
                          "--out", str(out), "--no-progress", "--no-plots"])
    assert code == 1
    printed = capsys.readouterr().out
    assert "seed 1" in printed and "injected failure" in printed
    lines = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    assert [(r["seed"], r["status"]) for r in lines] == [(0, "ok"), (1, "error"), (2, "ok")]
    doc = json.loads((out / "results.json").read_text())
    assert doc["failures"][0]["seed"] == 1 and doc["failures"][0]["reset_seed"] == bad
    assert doc["summary"]["orca"]["n_episodes"] == 2 and doc["summary"]["orca"]["n_failed"] == 1


def test_end_to_end_orca_and_dwa_on_the_crossing(tmp_path):
    out = tmp_path / "out"
    code = evaluate.main(["--controller", "orca", "--controller", "dwa", "--opt", SHORT, "--episodes", "1",
                          "--seeds", "3", "--out", str(out), "--no-progress"])
    assert code == 0
    doc = json.loads((out / "results.json").read_text())
    eps = doc["episodes"]
    assert len(eps) == 2 and all(r["status"] == "ok" for r in eps)
    # Same scenarios for both controllers.
    by = {c: [r["reset_seed"] for r in eps if r["controller"] == c] for c in ("orca", "dwa")}
    assert by["orca"] == by["dwa"] == [episode_seed(3, 0)]
    for r in eps:
        straight = math.dist(r["start_position"], r["final_position"])
        assert r["path_length_m"] >= straight - 1e-6
        assert 0 <= r["n_compliant"] <= r["n_encounters"]
        assert (r["compliance_score"] is None) == (r["n_encounters"] == 0)
        assert all(r[f"fail_{rule}"] <= r["n_encounters"] for rule in ("8", "13", "14", "15", "16", "17", "safety"))
        assert sum(r[f"fail_{rule}"] > 0 for rule in ("8", "13", "14", "15", "16", "17", "safety")) >= (
            r["n_encounters"] - r["n_compliant"] > 0)
        assert r["energy_mj"] > 0 and r["decision_ms_mean"] > 0 and r["steps"] == r["n_calls"] > 0
        assert sum((r["success"], r["collision"], r["grounding"], r["timeout"], r["out_of_area"])) == 1
        assert r["min_range_m"] <= min(r["min_range_per_target_m"])
    for ctrl in ("orca", "dwa"):
        m = doc["summary"][ctrl]["metrics"]
        for key in ("success_rate_pct", "collision_rate_pct", "grounding_rate_pct", "timeout_rate_pct"):
            assert 0.0 <= m[key]["mean"] <= 100.0
        assert m["decision_ms_p95"]["mean"] >= 0.0
    assert doc["command"][:3] == ["python", "-m", "sb3_colregs.evaluate"]
    for name in ("results.csv", "episodes.csv", "trajectories.png", "metrics.png"):
        assert (out / name).stat().st_size > 0
    assert (out / "metrics.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_end_to_end_imazu_case_table(tmp_path, capsys):
    out = tmp_path / "out"
    code = evaluate.main(["--controller", "orca", "--env", "ColregsImazu-v0", "--cases", "2", "--episodes", "1",
                          "--seeds", "0", "--out", str(out), "--no-progress", "--no-plots"])
    assert code == 0
    doc = json.loads((out / "results.json").read_text())
    assert list(doc["per_case"]["orca"]) == ["2"]
    assert doc["episodes"][0]["case"] == 2 and doc["episodes"][0]["scenario"] == "imazu-2"
    assert doc["episodes"][0]["reset_seed"] == episode_seed(0, 0, case=2)
    assert "Imazu cases" in capsys.readouterr().out


def test_learned_controllers_run_with_the_threads_asked_for(tmp_path, monkeypatch):
    """A policy's actions depend on torch's intra-op thread count (tests/golden), so evaluate pins it (default 1)."""
    import torch

    from sb3_colregs.pretrained import checkpoint_path

    monkeypatch.setattr(evaluate, "load_controller", lambda kind, model, env: ORCAController())
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        code = evaluate.main(["--controller", "tesac", "--model", str(checkpoint_path("tesac_static_cpu")),
                              "--episodes", "1", "--seeds", "0", "--opt", "scenario_kwargs={route_length: 600.0}",
                              "--no-plots", "--no-progress", "--out", str(tmp_path / "out")])
        assert code == 0 and torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)
    with pytest.raises(SystemExit):
        evaluate.main(["--controller", "orca", "--threads", "0", "--out", str(tmp_path / "bad")])


def test_the_episode_outcomes_partition_the_episodes_in_the_table():
    """Success, collision, grounding, timeout and leaving the chart are the five ways an episode ends: their rates
    add up to 100 % (a policy that drives off the chart must not show as missing success only)."""
    from sb3_colregs.evaluation.aggregate import METRICS, seed_metrics

    outcomes = ("success", "collision", "grounding", "timeout", "out_of_area")
    ends = ["success", "success", "out_of_area", "out_of_area", "out_of_area", "timeout", "collision", "grounding"]
    records = [{"controller": "x", "seed": 0, "episode": i, "status": "ok", **{k: k == end for k in outcomes}}
               for i, end in enumerate(ends)]
    m = seed_metrics(records)
    assert m["out_of_area_rate_pct"] == pytest.approx(100.0 * 3 / 8)
    rates = ("success_rate_pct", "collision_rate_pct", "grounding_rate_pct", "timeout_rate_pct",
             "out_of_area_rate_pct")
    assert sum(m[k] for k in rates) == pytest.approx(100.0)
    assert ("out_of_area_rate_pct", "Out-of-area rate (%)") in METRICS
