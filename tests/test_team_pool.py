"""The adversary pool (torch-free): PFSP weights against the formula, picking, disk round trip, the opponent wrapper."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_colregs.teams import make_team_env
from sb3_colregs.teams.heuristics import DirectRush, Evasive
from sb3_colregs.teams.pool import MANIFEST, AdversaryPool, PoolMember, atomic_write_text, pfsp_weights
from sb3_colregs.teams.pool_env import PoolOpponentEnv


def _pool(tmp_path=None, seed=3, **kw) -> AdversaryPool:
    pool = AdversaryPool(tmp_path, seed=seed, **kw)
    for name in ("direct_rush", "split_rush", "evasive", "gap_runner"):
        pool.add_heuristic(name, "red")
    return pool


def _set_results(pool: AdversaryPool, results: dict[str, list[str]]) -> None:
    for name, outs in results.items():
        for r in outs:
            pool.record(name, r)


def test_pool_is_torch_free():
    import subprocess

    code = ("import sys, sb3_colregs.teams.pool, sb3_colregs.teams.pool_env; "
            "print(any(m in sys.modules for m in ('torch', 'stable_baselines3')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_probabilities_match_the_formula_on_hand_set_win_rates():
    pool = _pool(p=2.0, floor=0.05)
    # Learner's records: 3/4 wins, 1/4 wins (a loss and two draws), no game, 10/10 wins.
    _set_results(pool, {"direct_rush": ["win", "win", "loss", "win"], "split_rush": ["win", "loss", "draw", "draw"],
                        "gap_runner": ["win"] * 10})
    # By hand: weights (1 - 0.75)^2 = 0.0625, (1 - 0.25)^2 = 0.5625, (1 - 0)^2 = 1, max(0^2, 0.05) = 0.05.
    w = np.array([0.0625, 0.5625, 1.0, 0.05])
    expected = w / w.sum()
    probs = pool.probabilities("red")
    assert list(probs) == ["direct_rush", "split_rush", "evasive", "gap_runner"]
    np.testing.assert_allclose(list(probs.values()), expected, rtol=0, atol=1e-15)
    assert pool.members["split_rush"].win_rate == 0.25
    assert pool.members["evasive"].win_rate == 0.0  # never played: the largest weight


def test_window_keeps_the_recent_results_only():
    pool = _pool(window=3)
    _set_results(pool, {"evasive": ["loss", "loss", "win", "win", "win"]})
    m = pool.members["evasive"]
    assert m.recent == ["win", "win", "win"] and m.win_rate == 1.0
    assert (m.wins, m.losses, m.draws, m.games) == (3, 2, 0, 5)


@settings(max_examples=40, derandomize=True, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=2, max_size=6), st.floats(0.0, 4.0), st.floats(0.01, 1.0))
def test_pfsp_weights_properties(rates, p, floor):
    w = pfsp_weights(rates, p, floor)
    assert np.all(w >= floor) and np.all(w <= 1.0)
    order = np.argsort(rates, kind="stable")
    assert np.all(np.diff(w[order]) <= 1e-12)  # a member the learner beats more often is never more likely
    for r, x in zip(rates, w):
        assert x == pytest.approx(max((1.0 - r) ** p, floor), abs=1e-12)


def test_pick_frequencies_follow_the_probabilities():
    pool = _pool(seed=0)
    _set_results(pool, {"direct_rush": ["win"] * 9 + ["loss"], "split_rush": ["loss"] * 10})
    probs = pool.probabilities("red")
    n = 4000
    picks = [pool.pick("red") for _ in range(n)]
    for name, prob in probs.items():
        # Binomial 4.5 sigma band around n p.
        assert abs(picks.count(name) - n * prob) <= 4.5 * np.sqrt(n * prob * (1 - prob)) + 1


def test_side_filter_and_validation(tmp_path):
    pool = _pool(tmp_path)
    pool.add_heuristic("zone_guard", "blue")
    assert "zone_guard" not in pool.probabilities("red")
    assert list(pool.probabilities("blue")) == ["zone_guard"]
    with pytest.raises(ValueError, match="side"):
        pool.add_heuristic("zone_guard", "red", name="zg2")
    with pytest.raises(ValueError, match="already"):
        pool.add_heuristic("evasive", "red")
    with pytest.raises(ValueError, match="does not exist"):
        pool.add(PoolMember("snap", "snapshot", "snap.zip", "any"))
    with pytest.raises(ValueError, match="result"):
        pool.record("evasive", "won")
    with pytest.raises(ValueError, match="floor"):
        AdversaryPool(floor=0.0)
    with pytest.raises(ValueError, match="p:"):
        AdversaryPool(p=-1.0)
    with pytest.raises(ValueError, match="loader"):
        (tmp_path / "snap.zip").write_bytes(b"zip")
        pool.add(PoolMember("snap", "snapshot", "snap.zip", "any"))
        pool.policy("snap")


def test_round_trip_through_disk(tmp_path):
    pool = _pool(tmp_path, seed=11)
    (tmp_path / "snapshot_100.zip").write_bytes(b"not really a model")
    pool.add(PoolMember("snapshot_100", "snapshot", "snapshot_100.zip", "any", added_at=100))
    _set_results(pool, {"direct_rush": ["win", "draw"], "snapshot_100": ["loss"], "evasive": ["win"] * 3})
    for _ in range(5):  # advance the generator: the saved state is mid-stream
        pool.pick("red")
    pool.save()
    loaded = AdversaryPool.load(tmp_path)
    assert loaded.names == pool.names
    for name in pool.names:
        assert loaded.members[name] == pool.members[name]
    assert (loaded.p, loaded.floor, loaded.window) == (pool.p, pool.floor, pool.window)
    assert loaded.probabilities("red") == pool.probabilities("red")
    assert [loaded.pick("red") for _ in range(50)] == [pool.pick("red") for _ in range(50)]
    assert not [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    # The manifest is plain JSON that names every member.
    manifest = json.loads((tmp_path / MANIFEST).read_text())
    assert [m["name"] for m in manifest["members"]] == pool.names


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path):
    path = tmp_path / "pool.json"
    atomic_write_text(path, "old")

    with pytest.raises(TypeError):
        atomic_write_text(path, 123)  # type: ignore[arg-type]
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["pool.json"]


class _Source:
    def __init__(self):
        self.calls: list[str] = []
        self.names = iter(["evasive", "direct_rush", "evasive"])

    def next_opponent(self, side):
        self.calls.append(side)
        name = next(self.names)
        return name, Evasive() if name == "evasive" else DirectRush()


def test_pool_opponent_env_picks_at_every_reset():
    env = PoolOpponentEnv(make_team_env("area_defense", n_defenders=1, n_attackers=1, window=2, max_vessels=4,
                                        attacker_range=(700.0, 800.0), defender_range=(1500.0, 1600.0)))
    source = _Source()
    env.set_source(source)
    _, infos = env.reset(seed=0)
    assert isinstance(env.unwrapped.opponent, Evasive) and infos["defender_0"]["opponent"] == "evasive"
    info = {}
    while env.agents:
        *_, infos = env.step({"defender_0": np.zeros(2)})
        info = infos["defender_0"]
    assert info["episode_opponent"] == "evasive" and info["outcome"] in ("win", "loss", "draw")
    _, infos = env.reset()
    assert isinstance(env.unwrapped.opponent, DirectRush) and infos["defender_0"]["opponent"] == "direct_rush"
    assert source.calls == ["red", "red"]
