"""Global–local coordination (paper enhancement 5, Sec. 3.5).

The :class:`Coordinator` owns the grid planner on the chart's cost grid, turns its cell path into
smooth waypoints (:func:`~sb3_colregs.planning.smoothing.smooth_path`) and, every decision step,
gives the local controller (TE-SAC, ORCA, DWA) its :class:`Guidance`: the next waypoints, the
cross-track and heading errors, the progress and the distance to the goal.

Two feedback paths from the local level to the global one close the loop:

1. **Sustained cross-track error.** If ``|CTE| > cte_max`` holds for ``cte_time`` seconds the ship
   evidently cannot hold that part of the route (current set, traffic it is giving way to, a tight
   passage). Planning again through the same corridor would reproduce the problem, so the cells
   within ``inflation_radius`` of the route stretch from where the deviation began to the ship's
   present along-track position (both ends extended by ``inflation_radius``) get their cost multiplied by
   ``inflation_factor`` (taking the larger factor, never compounding, for the rest of the episode),
   and the route is replanned from the ship's position. As the ship is now off to the side, the new
   route usually starts along the water it is actually in.
2. **Requests from the local controller** (:meth:`Coordinator.request_replan`), e.g. when the DCPA
   to a target stays below the safe distance, typically after :meth:`Coordinator.set_predicted_obstacles`
   has put EKF-predicted target positions into the costs
   (:func:`~sb3_colregs.planning.obstacle_costs.obstacle_multipliers`).

Both are rate-limited by ``replan_cooldown``; a request made during the cooldown waits for its end.
Cell costs are ``land cost × route inflation × obstacle multiplier``, pushed to D* Lite with
``update_costs`` so a replan is incremental.

Per step without a replan, :meth:`Coordinator.update` does scalar arithmetic on a few segments
near the current index (no array allocation besides the small waypoint window).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sb3_colregs.planning.dstar_lite import DStarLite
from sb3_colregs.planning.obstacle_costs import GridGeometry, cells_in_disks, max_per_cell, obstacle_multipliers
from sb3_colregs.planning.smoothing import SmoothingInfo, smooth_path
from sb3_colregs.units import wrap_to_pi

#: Segments beyond the current one searched per step for the nearest segment.
_SEARCH_AHEAD = 3


class UnreachableGoalError(ValueError):
    """The goal cannot be reached from the start on the chart (land, or start/goal on land)."""


@dataclass
class CoordinatorConfig:
    """Settings of the :class:`Coordinator` (metres, seconds).

    :param cte_max: cross-track error that counts as "off the route" (m).
    :param cte_time: how long it must last continuously before inflation + replan (s).
    :param inflation_radius: radius around the deviated route stretch whose cells are inflated (m).
    :param inflation_factor: cost multiplier of those cells (> 1).
    :param replan_cooldown: minimum time between two replans (s).
    :param n_lookahead: waypoints returned ahead of the ship (≥ 1).
    :param acceptance_radius: a waypoint closer than this counts as reached (m).
    :param waypoint_spacing: largest distance between route waypoints (m).
    :param min_turn_radius: turning radius the route must respect (m), e.g. 556 m for the Mariner
        (``docs/reference/vessels.md``).
    :param land_inflation: distance over which the land cost penalty decays (m), ``Chart.cost_grid``.
    :param land_penalty: extra cost multiplier next to land, ``Chart.cost_grid``.
    :param shortcut_clearance: land clearance of the smoothing's line-of-sight shortcuts (m).
    :param obstacle_radius: radius around EKF-predicted target positions (m).
    :param obstacle_factor: cost multiplier at the present time of a predicted target (> 1).
    :param obstacle_decay: e-folding time of that multiplier over the prediction horizon (s).
    :param connectivity: 4 or 8 grid neighbours.
    :param planner: ``"dstar"`` (:class:`DStarLite`) or ``"two_level"`` (``TwoLevelPlanner``).
    """

    cte_max: float = 150.0
    cte_time: float = 30.0
    inflation_radius: float = 200.0
    inflation_factor: float = 4.0
    replan_cooldown: float = 30.0
    n_lookahead: int = 5
    acceptance_radius: float = 100.0
    waypoint_spacing: float = 100.0
    min_turn_radius: float = 300.0
    land_inflation: float = 250.0
    land_penalty: float = 4.0
    shortcut_clearance: float = 50.0
    obstacle_radius: float = 500.0
    obstacle_factor: float = 10.0
    obstacle_decay: float = 60.0
    connectivity: int = 8
    planner: str = "dstar"

    def __post_init__(self) -> None:
        positive = (
            "cte_max", "cte_time", "inflation_radius", "acceptance_radius", "waypoint_spacing",
            "min_turn_radius", "obstacle_radius", "obstacle_decay",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"CoordinatorConfig.{name} must be a finite number > 0, got {value!r}")
        for name in ("replan_cooldown", "land_inflation", "land_penalty", "shortcut_clearance"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"CoordinatorConfig.{name} must be a finite number >= 0, got {value!r}")
        for name in ("inflation_factor", "obstacle_factor"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 1):
                raise ValueError(f"CoordinatorConfig.{name} must be a finite number > 1, got {value!r}")
        if not (isinstance(self.n_lookahead, int) and self.n_lookahead >= 1):
            raise ValueError(f"CoordinatorConfig.n_lookahead must be an int >= 1, got {self.n_lookahead!r}")
        if self.connectivity not in (4, 8):
            raise ValueError(f"CoordinatorConfig.connectivity must be 4 or 8, got {self.connectivity!r}")
        if self.planner not in ("dstar", "two_level"):
            raise ValueError(f"CoordinatorConfig.planner must be 'dstar' or 'two_level', got {self.planner!r}")


@dataclass(slots=True)
class Guidance:
    """What the local controller gets from the global plan each step.

    :param waypoints: (n_lookahead, 2) next waypoints (north, east); padded with the goal near the end.
    :param cross_track_error: signed distance from the route segment (m), + = ship to starboard of it.
    :param heading_error: route course − heading, wrapped to [-π, π) (rad); turn this much to starboard.
    :param course: course of the route segment (rad).
    :param along_track: progress along the route (m): projection onto the current segment's line,
        clipped to [0, route_length].
    :param route_length: length of the current route (m).
    :param distance_to_goal: straight-line distance to the goal (m).
    :param segment: index of the current route segment.
    :param replanned: whether this update replanned the route.
    """

    waypoints: np.ndarray
    cross_track_error: float
    heading_error: float
    course: float
    along_track: float
    route_length: float
    distance_to_goal: float
    segment: int
    replanned: bool


class Coordinator:
    """Global route on the chart plus the per-step guidance and the replanning feedback loop.

    :param chart: a ``world.chart.Chart``.
    :param config: settings (defaults if None).
    :param current: optional current for a current-aware (travel-time) plan: an object with
        ``on_grid(chart) -> (rows, cols, 2)`` (``world.current.CurrentField``) or that array.
    :param ship_speed: ship speed through the water (m/s); required with ``current``.
    """

    def __init__(
        self,
        chart: Any,
        config: CoordinatorConfig | None = None,
        current: Any = None,
        ship_speed: float | None = None,
    ) -> None:
        self.chart = chart
        self.config = config if config is not None else CoordinatorConfig()
        self.geometry = GridGeometry.of(chart)
        self._current = None
        if current is not None:
            self._current = np.asarray(current.on_grid(chart) if hasattr(current, "on_grid") else current, float)
            if ship_speed is None or not (math.isfinite(ship_speed) and ship_speed > 0):
                raise ValueError(f"ship_speed must be a finite number > 0 with a current, got {ship_speed!r}")
        self.ship_speed = ship_speed
        self.base_costs = chart.cost_grid(inflation_m=self.config.land_inflation, penalty=self.config.land_penalty)
        self._planner: Any = None
        self._goal: np.ndarray | None = None
        self.replan_log: list[tuple[float, str]] = []
        self.failed_replans = 0
        self.smoothing_info: SmoothingInfo | None = None

    # ------------------------------------------------------------------ planning
    def plan(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Plan the global route and reset all feedback state (call at episode reset).

        :param start: (2,) own-ship position (north, east) in m.
        :param goal: (2,) goal position.
        :return: (k, 2) route waypoints (copy), first = ``start``, last = ``goal``.
        :raises UnreachableGoalError: start or goal on land / outside the chart, or no path.
        """
        start, goal = self._point(start, "start"), self._point(goal, "goal")
        if np.allclose(start, goal, rtol=0.0, atol=1e-6):
            raise ValueError(f"start and goal coincide at {start.tolist()}")
        for name, p in (("start", start), ("goal", goal)):
            if not self.chart.in_area(p[None])[0]:
                raise UnreachableGoalError(f"{name} {p.tolist()} is outside the chart area {self.chart.area}")
        rows, cols = self.chart.cell_of(np.stack([start, goal]))
        for name, r, c in (("start", rows[0], cols[0]), ("goal", rows[1], cols[1])):
            if not np.isfinite(self.base_costs[r, c]):
                raise UnreachableGoalError(f"{name} cell ({r}, {c}) is land on the chart")
        self._goal = goal
        self._route_mult = np.ones(self.geometry.shape)
        self._obstacle_mult = np.ones(self.geometry.shape)
        self._obstacle_cells = np.zeros((0, 2), dtype=np.intp)
        cls = DStarLite
        if self.config.planner == "two_level":
            from sb3_colregs.planning.two_level import TwoLevelPlanner

            cls = TwoLevelPlanner
        self._planner = cls(
            self.base_costs,
            (int(rows[0]), int(cols[0])),
            (int(rows[1]), int(cols[1])),
            connectivity=self.config.connectivity,
            current=self._current,
            speed=self.ship_speed,
            cell_size=self.geometry.resolution,
        )
        path, _ = self._planner.plan()
        if not path:
            raise UnreachableGoalError(f"no sea route from {start.tolist()} to {goal.tolist()} on the chart")
        self.replan_log = [(0.0, "initial")]
        self.failed_replans = 0
        self._pending: str | None = None
        self._last_replan_t = -math.inf
        self._set_route(start, path)
        return self.route

    def _point(self, p: Any, name: str) -> np.ndarray:
        arr = np.asarray(p, dtype=np.float64)
        if arr.shape != (2,) or not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be a finite (2,) position (north, east), got {arr!r}")
        return arr

    def _set_route(self, start: np.ndarray, path: list[tuple[int, int]]) -> None:
        assert self._goal is not None
        cells = np.asarray(path, dtype=np.intp).reshape(-1, 2)
        inner = self.chart.cell_center(cells[1:-1, 0], cells[1:-1, 1]) if len(cells) > 2 else np.zeros((0, 2))
        raw = np.concatenate([start[None], inner.reshape(-1, 2), self._goal[None]])
        cfg = self.config
        self.raw_path = raw
        wp, self.smoothing_info = smooth_path(
            raw,
            self.chart,
            cfg.min_turn_radius,
            cfg.waypoint_spacing,
            clearance=cfg.shortcut_clearance,
            cost_grid=self.base_costs * self._route_mult * self._obstacle_mult,
        )
        self._wp = wp
        self._goal_ne = (float(wp[-1, 0]), float(wp[-1, 1]))  # the route's last waypoint, read every step
        seg = np.diff(wp, axis=0)
        length = np.hypot(seg[:, 0], seg[:, 1])
        self._seg_len = length.tolist()
        self._seg_dir = (seg / length[:, None]).tolist()
        self._seg_start = wp[:-1].tolist()
        self._seg_course = np.arctan2(seg[:, 1], seg[:, 0]).tolist()
        self._cum = np.concatenate([[0.0], np.cumsum(length)]).tolist()
        self._n_seg = len(self._seg_len)
        n = cfg.n_lookahead
        self._lookahead = np.concatenate([wp[1:], np.repeat(wp[-1:], n, axis=0)])
        self._segment = 0
        self._exceed_since: float | None = None
        self._exceed_from = 0.0

    @property
    def route(self) -> np.ndarray:
        """(k, 2) current route waypoints (copy)."""
        self._require()
        return self._wp.copy()

    @property
    def costs(self) -> np.ndarray:
        """(rows, cols) cell costs the planner uses now (copy)."""
        self._require()
        return self.base_costs * self._route_mult * self._obstacle_mult

    @property
    def route_multipliers(self) -> np.ndarray:
        """(rows, cols) route-inflation multipliers from the cross-track feedback (copy)."""
        self._require()
        return self._route_mult.copy()

    def _require(self) -> None:
        if self._planner is None:
            raise RuntimeError("Coordinator.plan(start, goal) must be called first")

    def _push_costs(self, cells: np.ndarray) -> None:
        if cells.shape[0] == 0:
            return
        r, c = cells[:, 0], cells[:, 1]
        self._planner.update_costs(cells, self.base_costs[r, c] * self._route_mult[r, c] * self._obstacle_mult[r, c])

    def _replan(self, position: np.ndarray, t: float, reason: str) -> bool:
        r, c = self.chart.cell_of(position[None])
        self._planner.move_start((int(r[0]), int(c[0])))
        path, _ = self._planner.plan()
        self._last_replan_t = t
        if not path:
            # Keep following the old route (e.g. the ship's cell became blocked); the env sees the count.
            self.failed_replans += 1
            return False
        self.replan_log.append((t, reason))
        self._set_route(position, path)
        return True

    # ------------------------------------------------------------------ feedback inputs
    def request_replan(self, reason: str = "local controller") -> None:
        """Ask for a replan at the next :meth:`update` (after the cooldown if one is running)."""
        self._require()
        self._pending = str(reason)

    def set_predicted_obstacles(
        self, predicted_positions: np.ndarray, dt: float, replan: bool = False
    ) -> None:
        """Replace the predicted-target cost layer (cells around EKF predictions).

        :param predicted_positions: (m, k, 2) positions of m targets at ``dt, 2 dt, … k dt`` ahead
            (``MultiTargetTracker.predict_positions``); an empty (0, k, 2) array clears the layer.
        :param dt: spacing of the predictions (s).
        :param replan: also request a replan.
        """
        self._require()
        cfg = self.config
        cells, mult = obstacle_multipliers(
            self.geometry, predicted_positions, cfg.obstacle_radius, cfg.obstacle_factor, dt, cfg.obstacle_decay
        )
        old = self._obstacle_cells
        self._obstacle_mult[old[:, 0], old[:, 1]] = 1.0
        self._obstacle_mult[cells[:, 0], cells[:, 1]] = mult
        self._obstacle_cells = cells
        self._push_costs(np.concatenate([old, cells]))
        if replan:
            self.request_replan("predicted obstacles")

    def _inflate_route(self, s_from: float, s_to: float) -> None:
        """Multiply the cost of the cells near the route between along-track ``s_from`` and ``s_to``."""
        cfg = self.config
        s_from, s_to = max(s_from, 0.0), min(s_to, self._cum[-1])
        s = np.linspace(s_from, s_to, int(np.ceil((s_to - s_from) / (0.5 * self.geometry.resolution))) + 1)
        cum = np.asarray(self._cum)
        pts = np.stack([np.interp(s, cum, self._wp[:, 0]), np.interp(s, cum, self._wp[:, 1])], axis=1)
        rows, cols, _ = cells_in_disks(self.geometry, pts, cfg.inflation_radius)
        cells, _ = max_per_cell(self.geometry, rows, cols, np.ones(rows.size))
        r, c = cells[:, 0], cells[:, 1]
        self._route_mult[r, c] = np.maximum(self._route_mult[r, c], cfg.inflation_factor)
        self._push_costs(cells)

    # ------------------------------------------------------------------ per step
    def update(self, position: np.ndarray, heading: float, t: float) -> Guidance:
        """Guidance for this step; runs the feedback loop (may replan).

        :param position: (2,) own-ship position (north, east) in m (an array or a pair of floats).
        :param heading: own-ship heading ψ (rad).
        :param t: simulation time (s), non-decreasing.
        :return: the :class:`Guidance`.
        """
        self._require()
        pn, pe = float(position[0]), float(position[1])
        replanned = False
        along, cte = self._track(pn, pe)
        cfg = self.config
        cooled = t - self._last_replan_t >= cfg.replan_cooldown
        if abs(cte) > cfg.cte_max:
            if self._exceed_since is None:
                self._exceed_since, self._exceed_from = t, along
            elif t - self._exceed_since >= cfg.cte_time and cooled:
                self._inflate_route(self._exceed_from - cfg.inflation_radius, along + cfg.inflation_radius)
                replanned = self._replan(np.array([pn, pe]), t, "cross-track error")
                self._exceed_since = None
        else:
            self._exceed_since = None
        if self._pending is not None and cooled and not replanned:
            replanned = self._replan(np.array([pn, pe]), t, self._pending)
            self._pending = None
        if replanned:
            along, cte = self._track(pn, pe)
        k = self._segment
        course = self._seg_course[k]
        gn, ge = self._goal_ne
        return Guidance(
            waypoints=self._lookahead[k : k + cfg.n_lookahead].copy(),
            cross_track_error=cte,
            heading_error=wrap_to_pi(course - heading),
            course=course,
            along_track=along,
            route_length=self._cum[-1],
            distance_to_goal=math.hypot(gn - pn, ge - pe),
            segment=k,
            replanned=replanned,
        )

    def _track(self, pn: float, pe: float) -> tuple[float, float]:
        """Advance the segment index (nearest of the next few, then waypoint acceptance) and return
        ``(along-track, cross-track)``."""
        k, last = self._segment, self._n_seg - 1
        best, best_d = k, math.inf
        j = k
        # Nearest of the next few segments; keep walking while the next one is nearer still (only
        # after a jump, e.g. the first update far along the route).
        while j <= last:
            (an, ae), (dn, de), length = self._seg_start[j], self._seg_dir[j], self._seg_len[j]
            rn, re = pn - an, pe - ae
            proj = min(max(rn * dn + re * de, 0.0), length)
            d = math.hypot(rn - proj * dn, re - proj * de)
            if d < best_d:
                best, best_d = j, d
            elif j >= k + _SEARCH_AHEAD:
                break
            j += 1
        k = best
        if k < last:
            an, ae = self._seg_start[k + 1]
            if math.hypot(pn - an, pe - ae) <= self.config.acceptance_radius:
                k += 1
        self._segment = k
        (an, ae), (dn, de) = self._seg_start[k], self._seg_dir[k]
        rn, re = pn - an, pe - ae
        proj = rn * dn + re * de
        # Unclamped projection keeps the progress continuous when a waypoint is accepted early.
        along = min(max(self._cum[k] + proj, 0.0), self._cum[-1])
        # d × r > 0 when the ship is to starboard of the segment direction (NED, clockwise angles).
        return along, dn * re - de * rn
