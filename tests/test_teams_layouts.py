"""Seeded task layouts keep their geometric promises; team metrics, Wilson intervals and the episode picture."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point

from sb3_colregs.colregs import score_episode
from sb3_colregs.colregs.trajectory import Trajectory
from sb3_colregs.teams import TaskParams, generate_layout, make_heuristic, make_team_env, outcome_rates, wilson_interval
from sb3_colregs.teams.plot import plot_team_episode, save_team_episode_plot


def _dist(a, b) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def _starts(layout):
    spec = layout.spec
    pts = [spec.own_ship.start] + [t.position for t in spec.targets]
    return [np.array(p) for p in pts]


@settings(max_examples=8, derandomize=True, deadline=None)
@given(seed=st.integers(0, 10_000), task=st.sampled_from(["area_defense", "escort", "pursuit_evasion"]))
def test_generated_layouts_keep_their_promises(seed, task):
    params = TaskParams.for_task(task, n_islands=1)
    layout = generate_layout(params, np.random.default_rng(seed))
    again = generate_layout(params, np.random.default_rng(seed))
    assert layout.spec == again.spec  # seeded: the same layout
    starts = _starts(layout)
    n0, n1, e0, e1 = layout.spec.area
    assert all(n0 < p[0] < n1 and e0 < p[1] < e1 for p in starts)
    blue, red = starts[: layout.n_blue], starts[layout.n_blue: layout.n_blue + layout.n_red]
    assert (len(blue), len(red)) == (params.n_blue, params.n_red)
    if task == "area_defense":
        c = layout.zone_centre
        assert all(params.attacker_range[0] - 1e-6 <= _dist(p, c) <= params.attacker_range[1] + 1e-6 for p in red)
        assert all(params.defender_range[0] - 1e-6 <= _dist(p, c) <= params.defender_range[1] + 1e-6 for p in blue)
        assert all(_dist(a, b) >= 250.0 for i, a in enumerate(red) for b in red[i + 1:])
    elif task == "escort":
        e = starts[layout.escorted]
        assert all(_dist(p, e) == pytest.approx(params.escort_distance) for p in blue)
        assert _dist(e, layout.escorted_goal) == pytest.approx(params.route_length)
    else:
        c = layout.escape_centre
        assert all(_dist(p, c) <= params.evader_spread + 1e-6 for p in red)
        assert all(_dist(p, c) == pytest.approx(params.pursuer_ring) for p in blue)
    # Neutral tracks (straight, constant course) keep neutral_clearance from every team start.
    for row in layout.neutrals:
        t = layout.spec.targets[row - 1]
        a = np.array(t.position)
        b = a + 2.0 * params.area_size / params.neutral_speed[0] * t.speed * np.array([math.cos(t.course),
                                                                                   math.sin(t.course)])
        for p in blue + red:
            s = float(np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0))
            assert _dist(p, a + s * (b - a)) >= params.neutral_clearance - 1e-6
    # The island keeps 250 m from every team start.
    for isl in layout.spec.islands:
        poly = isl.polygon()
        assert all(poly.distance(Point(*p)) >= 250.0 - 1e-6 for p in blue + red)


def test_wilson_interval_solves_its_defining_equation():
    z = 1.959963984540054
    for k, n in ((0, 20), (3, 20), (10, 20), (20, 20), (7, 13)):
        lo, hi = wilson_interval(k, n)
        p_hat = k / n
        for p in (lo, hi):  # the endpoints are the roots of (p̂ − p)² = z² p (1 − p) / n
            assert (p_hat - p) ** 2 == pytest.approx(z * z * p * (1 - p) / n, abs=1e-12)
        assert lo <= p_hat <= hi
    assert wilson_interval(0, 20)[1] == pytest.approx(z * z / (20 + z * z))  # k = 0: upper = z²/(n + z²)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError, match="k, n"):
        wilson_interval(5, 3)
    rates = outcome_rates([{"outcome": "win"}] * 3 + [{"outcome": "draw"}])
    assert (rates["n"], rates["win"]["k"], rates["draw"]["rate"], rates["loss"]["k"]) == (4, 3, 0.25, 0)


def _play(task, seed, **kw):
    env = make_team_env(task, time_limit=150.0, window=1, **kw)
    env.reset(seed=seed)
    blue = make_heuristic("intercept")
    rng = np.random.default_rng(0)
    while env.agents:
        _, _, _, _, infos = env.step(blue.act(env.team_view("blue"), rng))
    return env, infos


def test_team_metrics_pool_the_compliance_of_each_ship_towards_the_neutrals():
    env, infos = _play("area_defense", 1, n_defenders=2, n_attackers=2, n_neutrals=3, opponent="evasive")
    m = infos["defender_0"]["episode_metrics"]
    assert m == infos["defender_1"]["episode_metrics"]
    assert m["n_encounters"] >= 2  # the check below compares something
    traj = env.world.trajectory()
    layout = env.layout
    n_enc = n_ok = 0
    for r in layout.blue:  # each defender's own trajectory against the neutrals only, scored independently
        idx = [r, *layout.neutrals]
        sub = Trajectory(time=traj.time, position=traj.position[:, idx], heading=traj.heading[:, idx],
                         course=traj.course[:, idx], speed=traj.speed[:, idx], length=traj.length[idx])
        c = score_episode(sub)
        n_enc += len(c.encounters)
        n_ok += c.n_compliant
        assert m["per_ship"][r]["n_encounters"] == len(c.encounters)
    assert (m["n_encounters"], m["n_compliant"]) == (n_enc, n_ok)
    assert m["compliance_rate"] == (n_ok / n_enc if n_enc else None)
    assert m["energy_mj"] == pytest.approx(sum(s["energy_mj"] for s in m["per_ship"]))
    assert m["episode_return"] == pytest.approx(np.mean([s["episode_return"] for s in m["per_ship"]]))
    assert m["outcome"] in ("win", "loss", "draw") and sum((m["win"], m["loss"], m["draw"])) == 1


def test_energy_of_a_ship_is_the_power_formula_summed_over_its_steps():
    env = make_team_env("pursuit_evasion", n_pursuers=1, n_evaders=1, n_neutrals=0, time_limit=80.0, window=1)
    env.reset(seed=2)
    blue = make_heuristic("intercept")
    p = env.world.params[0]
    expected = 0.0
    while env.agents:
        env.step(blue.act(env.team_view("blue"), np.random.default_rng(0)))
        u, d = float(env.world.fleet.speed[0]), float(env.world.fleet.rudder[0])
        # P = (c1 u + (c2 + c_d δ²) u²) u / η (the brake power of world/energy.py), held over the 1 s step.
        expected += (p.resistance_linear * u + (p.resistance_quadratic + p.rudder_drag * d * d) * u * u) * u \
            / p.propulsive_efficiency
    assert env.episode_metrics().per_ship[0]["energy_mj"] * 1e6 == pytest.approx(expected, rel=1e-12)


def test_the_picture_draws_every_track(tmp_path):
    env, _ = _play("escort", 3, n_escorts=2, n_attackers=2, opponent="split_rush")
    fig = plot_team_episode(env)
    lines = fig.axes[0].get_lines()
    traj = env.world.trajectory()
    for r in range(env.world.n):
        east, north = traj.position[:, r, 1] / 1000.0, traj.position[:, r, 0] / 1000.0
        assert any(len(ln.get_xdata()) == len(east) and np.allclose(ln.get_xdata(), east)
                   and np.allclose(ln.get_ydata(), north) for ln in lines)
    assert env.outcome() in fig.axes[0].get_title()
    path = save_team_episode_plot(tmp_path / "a" / "ep.png", env)
    assert path.exists() and path.stat().st_size > 10_000
