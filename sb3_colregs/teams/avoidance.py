"""Land and teammate clearance of the heuristics' heading commands: the last layer of
:func:`~sb3_colregs.teams.heuristics.steer`.

A heuristic says where a ship should head; this layer only bends that heading when holding it would put the
ship on land or into a teammate, so that a pursuer still pursues and an evader still evades. It tries the
commanded heading first and then headings ``step`` apart on alternate sides (starboard first at equal
deviation), ±180° at most. Each heading is judged by the path the ship would sail turning onto it: a rollout of
the :class:`~sb3_colregs.navigation.steering.HeadingController` cascade on the ship's first-order Nomoto model
(heading loop, turn-rate cap, rate lag, from the present heading and yaw rate) and of its first-order speed
response towards the speed command, in steps of :data:`ROLLOUT_STEP`. A turn that sweeps the bow across a
teammate or a coast is thus seen as such, which a test of the final heading alone misses. The first heading
whose path is

- *clear of land*: the path over ``land_lookahead / speed`` seconds keeps at least ``land_clearance`` from land
  (a ship already closer than that: does not get closer than it is now, so it may run along the coast or away);
- *clear of teammates*: the path keeps at least ``team_distance`` from each active teammate over
  ``team_horizon``. Ships are steered in index order, and a teammate already steered this step is predicted by
  the same rollout of the command it was given; the others on their present speed and course, turning at their
  present yaw rate. Teammates take turns by index: a ship keeps clear of the lower-indexed ones over the whole
  horizon and of the higher-indexed ones (which keep clear of it) only over its first ``last_resort``. One side
  yielding avoids the reciprocal "dance" of two ships that both turn; the short look-ahead towards the others
  covers a yielding ship that cannot get out of the way;

is taken. When no heading is clear of both, land wins: the land-clear heading with the widest teammate
separation, and with no land-clear heading at all the one whose path keeps farthest from land. Everything is a
deterministic function of the view (no random draw).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from sb3_colregs.navigation.steering import HeadingController
from sb3_colregs.teams.view import TeamView
from sb3_colregs.units import check_positive, wrap_to_pi
from sb3_colregs.world.chart import Chart

__all__ = ["ROLLOUT_STEP", "Clearance", "candidate_offsets", "clear_heading", "rollout"]

#: Step of the rollouts of :func:`clear_heading`, s. Paths are sampled every 16 m at 8 m/s; two ships closing at
#: 16 m/s are sampled 32 m apart, which puts a sampled closest approach of 50 m at most 2.5 m above the true one.
ROLLOUT_STEP: float = 2.0


@dataclass(frozen=True)
class Clearance:
    """Settings of :func:`clear_heading` (SI units; module docstring).

    :param land: keep clear of land.
    :param teammates: keep clear of teammates.
    :param land_lookahead: length of the path judged against land, m (its duration is this over the speed).
    :param land_clearance: least distance of the path from land, m.
    :param team_distance: least distance of the path from a teammate, m.
    :param team_horizon: duration of the path judged against the teammates, s.
    :param last_resort: fraction of ``team_horizon`` over which a ship keeps clear of its higher-indexed
        teammates, in [0, 1].
    :param step: angle between tried headings, rad.
    """

    land: bool = True
    teammates: bool = True
    land_lookahead: float = 400.0
    land_clearance: float = 75.0
    team_distance: float = 50.0
    team_horizon: float = 30.0
    last_resort: float = 1.0 / 3.0
    step: float = math.radians(10.0)

    def __post_init__(self) -> None:
        for name in ("land_lookahead", "land_clearance", "team_distance", "team_horizon", "step"):
            check_positive(f"Clearance.{name}", getattr(self, name))
        if self.step > math.pi:
            raise ValueError(f"Clearance.step: must be <= pi, got {self.step!r}")
        if not 0.0 <= self.last_resort <= 1.0:
            raise ValueError(f"Clearance.last_resort: must be in [0, 1], got {self.last_resort!r}")


def candidate_offsets(step: float) -> np.ndarray:
    """Heading offsets in the order they are tried: 0, +step, −step, +2 step, ... up to ±π (starboard first)."""
    k = np.arange(1, math.floor(math.pi / step + 1e-9) + 1)
    out = np.concatenate(([0.0], np.stack((k * step, -k * step), axis=1).ravel()))
    if abs(out[-2] - math.pi) < 1e-9:  # +π and −π are the same heading: keep one
        out = out[:-1]
    return out


def rollout(view: TeamView, i: int, headings: np.ndarray, speed: float, steps: int, dt: float = 1.0) -> np.ndarray:
    """(h, steps, 2) positions of ship ``i`` after each of ``steps`` steps of ``dt`` while it turns onto each of
    ``headings`` at the speed command ``speed`` (module docstring: heading controller on the first-order Nomoto
    model, first-order speed response).

    :param view: the side's view.
    :param i: index of the ship in ``view.agents``.
    :param headings: (h,) heading commands, rad.
    :param speed: speed command through water, m/s.
    :param steps: number of steps.
    :param dt: step, s.
    """
    p = view.params[i]
    ctl = HeadingController(p)
    u0 = float(view.water_speed[i])
    _, t_eq, r_cap = (float(np.asarray(x)) for x in ctl.constants(max(speed, u0)))
    # The closed rate loop is a first-order lag of τ_r T / (T + τ_r) (steering.py), the heading loop one of τ_ψ.
    # Exact discretisation of the two lags over a step (explicit Euler would make them too quick).
    a_rate = 1.0 - math.exp(-dt * (t_eq + ctl.tau_r) / (ctl.tau_r * t_eq))
    a_speed = 1.0 - math.exp(-dt / p.T_U) if p.T_U > 0 else 1.0
    psi0 = float(view.heading[i])
    # The heading error only shrinks by what the ship turns: wrapped once, then no wrapping is needed.
    err = np.asarray(wrap_to_pi(np.asarray(headings, dtype=np.float64) - psi0), dtype=np.float64)
    r = np.full(len(err), float(view.yaw_rate[i]))
    turned = np.zeros((len(err), steps + 1))  # heading change at the end of each step
    inv_tau = 1.0 / ctl.tau_psi
    done = steps
    for k in range(steps):
        if float(np.max(np.abs(err))) < 1e-3 and float(np.max(np.abs(r))) < 1e-4:
            # On its heading (0.06°) and hardly turning: the rest of the path is straight (off by < 1 m at 400 m).
            done = k
            break
            break
        r_d = np.minimum(np.maximum(err * inv_tau, -r_cap), r_cap)
        r_new = r + (r_d - r) * a_rate
        turn = (r + r_new) * (0.5 * dt)  # the mean turn rate over the step
        r = r_new
        err -= turn
        turned[:, k + 1] = turned[:, k] + turn
    turned[:, done + 1:] = turned[:, done:done + 1]
    # The heading in the middle of each step carries its run.
    psi = psi0 + 0.5 * (turned[:, :-1] + turned[:, 1:])
    u = speed + (u0 - speed) * (1.0 - a_speed) ** np.arange(1, steps + 1)  # the same for every heading
    run = (u * dt)[None, :]
    out = np.empty((len(err), steps, 2))
    out[..., 0] = view.position[i][0] + np.cumsum(run * np.cos(psi), axis=1)
    out[..., 1] = view.position[i][1] + np.cumsum(run * np.sin(psi), axis=1)
    return out


def _land_margin(chart: Chart, here: float, paths: np.ndarray, steps: int, c: Clearance) -> np.ndarray:
    """(h,) least land distance along each path's first ``steps`` points minus what is required of a ship
    ``here`` metres from land now."""
    d = chart.distance_to_land(paths[:, :steps].reshape(-1, 2)).reshape(len(paths), steps)
    return d.min(axis=1) - min(c.land_clearance, here - 1.0)


def _mate_paths(view: TeamView, mates: np.ndarray, planned: Mapping[int, tuple[float, float]], steps: int,
                dt: float) -> np.ndarray:
    """(m, steps, 2) predicted positions of the teammates: a rollout of the command already given to a teammate
    (``planned``), else its present ground speed and course turning at its present yaw rate."""
    out = np.empty((len(mates), steps, 2))
    t = dt * np.arange(1, steps + 1)
    for k, j in enumerate(mates.tolist()):
        if j in planned:
            heading, speed = planned[j]
            out[k] = rollout(view, j, np.array([heading]), speed, steps, dt)[0]
            continue
        vel = view.velocity[j]
        course = math.atan2(float(vel[1]), float(vel[0]))
        chi = course + float(view.yaw_rate[j]) * (t - 0.5 * dt)  # the course over each step (midpoint)
        step = float(np.hypot(*vel)) * dt * np.stack((np.cos(chi), np.sin(chi)), axis=-1)
        out[k] = view.position[j] + np.cumsum(step, axis=0)
    return out


def _mates_in_reach(view: TeamView, i: int, c: Clearance) -> np.ndarray:
    """Indices of the active teammates that could come within ``team_distance`` of ship ``i`` over the horizon."""
    mates = np.array([j for j in np.flatnonzero(view.active) if j != i], dtype=np.intp)
    if not mates.size:
        return mates
    own = max(float(np.hypot(*view.velocity[i])), float(view.max_speed[i]))
    their = np.maximum(np.hypot(*view.velocity[mates].T), view.max_speed[mates])
    gap = np.hypot(*(view.position[mates] - view.position[i]).T)
    return mates[gap < c.team_distance + (own + their) * c.team_horizon]


def _team_margin(view: TeamView, i: int, paths: np.ndarray, c: Clearance, dt: float,
                 planned: Mapping[int, tuple[float, float]]) -> np.ndarray | None:
    """(h,) least distance of each path from the teammates minus ``team_distance``; None when no teammate is
    active."""
    mates = _mates_in_reach(view, i, c)
    if not mates.size:
        return None
    steps = math.ceil(c.team_horizon / dt)
    theirs = _mate_paths(view, mates, planned, steps, dt)
    gap = paths[:, None, :steps, :] - theirs[None, :, :, :]  # (h, m, steps, 2)
    dist = np.hypot(gap[..., 0], gap[..., 1])
    # The higher-indexed teammates count over the first last_resort of the horizon only.
    short = max(1, math.ceil(c.last_resort * steps))
    counted = np.where((mates > i)[:, None] & (np.arange(steps) >= short)[None, :], np.inf, 0.0)
    return (dist + counted[None]).min(axis=(1, 2)) - c.team_distance


def clear_heading(view: TeamView, i: int, heading: float, speed: float, c: Clearance,
                  planned: Mapping[int, tuple[float, float]] | None = None) -> float:
    """The heading nearest to ``heading`` that keeps ship ``i`` of ``view`` clear of land and teammates (module
    docstring).

    :param view: the side's view (``view.chart`` gives the land; without it land is ignored).
    :param i: index of the ship in ``view.agents``.
    :param heading: the commanded heading, rad.
    :param speed: the speed command through water, m/s.
    :param c: the settings.
    :param planned: the (heading, speed) commands already given to teammates this step, by index (their paths
        are rolled out like this ship's; the others are predicted on their present turn).
    :return: the heading command, rad (``heading`` itself when it is clear).
    """
    planned = {} if planned is None else planned
    dt = ROLLOUT_STEP
    fast = max(speed, float(view.water_speed[i]), 1.0)
    land_steps = math.ceil(c.land_lookahead / fast / dt)
    team_steps = math.ceil(c.team_horizon / dt)
    chart = view.chart
    # Cheap tests first: no land within what the ship can sail, no teammate that can come close.
    here = math.inf
    if c.land and chart is not None and chart.islands:
        here = float(chart.distance_to_land(view.position[i][None, :])[0])
    check_land = chart is not None and here <= fast * land_steps * dt + c.land_clearance
    check_team = c.teammates and bool(_mates_in_reach(view, i, c).size)
    if not (check_land or check_team):
        return heading
    headings = np.asarray(wrap_to_pi(heading + candidate_offsets(c.step)), dtype=np.float64)
    steps = max(land_steps if check_land else 0, team_steps if check_team else 0)
    # In the order of trial and in growing chunks: in open water (the common case) the commanded heading alone
    # decides, and most bends are small.
    land_parts: list[np.ndarray] = []
    team_parts: list[np.ndarray] = []
    for lo, hi in ((0, 1), (1, 7), (7, len(headings))):
        subset = headings[lo:hi]
        paths = rollout(view, i, subset, speed, steps, dt)
        land = _land_margin(chart, here, paths, land_steps, c) if chart is not None and check_land else None
        team = _team_margin(view, i, paths, c, dt, planned) if check_team else None
        if land is None and team is None:
            return heading
        ok = np.ones(len(subset), dtype=bool)
        if land is not None:
            ok &= land >= 0.0
            land_parts.append(land)
        if team is not None:
            ok &= team >= 0.0
            team_parts.append(team)
        if ok.any():
            k = lo + int(np.argmax(ok))
            return heading if k == 0 else float(headings[k])
    # Here some teammate blocks every land-clear heading, or land blocks every heading.
    land_all = np.concatenate(land_parts) if land_parts else None
    if team_parts:
        team_all = np.concatenate(team_parts)
        land_ok = np.ones(len(headings), dtype=bool) if land_all is None else land_all >= 0.0
        if land_ok.any():
            k = int(np.argmax(np.where(land_ok, team_all, -np.inf)))  # argmax keeps the least deviation of ties
            return float(headings[k])
    return float(headings[int(np.argmax(land_all))]) if land_all is not None else heading
