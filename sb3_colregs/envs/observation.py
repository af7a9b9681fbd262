"""Observation builder: the per-frame graph of vessels plus the own-ship (ego) vector, stacked over a window.

Layout (``docs/design.md``): a ``Dict`` of dense padded arrays, window of k frames, oldest first.

* ``nodes`` (k, N_max, F): row 0 = own ship, then the targets inside the sensor range, nearest first; columns
  :data:`~sb3_colregs.envs.graph_features.NODE_FEATURES` (positions and velocities in the own-ship body frame).
* ``mask`` (k, N_max): 1 for a real vessel.
* ``rules`` (k, N_max, 6): one-hot latched responsibility code (:class:`~sb3_colregs.colregs.Encounter`) of the
  own ship towards each target (row 0 and padding all zeros).
* ``ego`` (k, F_ego): columns :data:`EGO_FEATURES` — own motion, guidance from the global plan, the goal, the
  static layer as ranges to land in sectors around the bow, and the current; with ``manoeuvre=True`` four more
  at the end: the role-aware stack's active COLREGs manoeuvre (whether one is active, its course relative to the
  own course over ground as cos/sin, its speed as a fraction of the cruise speed), which a learned controller on
  the role-aware stack needs in order to follow it (the COLREGs expert's actions depend on it).
* ``confidence`` (k, N_max), only with ``confidence=True`` (the env's ``observation="fused"``): the fusion's
  confidence of each node's track (row 0, the own ship, 1; padding 0). A separate key, so that the node feature
  count, and with it every model trained on the ground-truth layout, stays the same.

At reset the window is filled with copies of the first frame; each step it slides by one (in place). Every
returned array is freshly allocated (never a view of internal state).

:meth:`ObservationBuilder.frame` and :meth:`~ObservationBuilder.ego_vector` are the numpy reference;
:meth:`ObservationBuilder.push_state` slides the window by a frame built from the same inputs with the scalar,
bit-identical twins of :mod:`sb3_colregs.envs.frame_rows`, written straight into the window (the env's step).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from sb3_colregs.envs.frame_rows import CTE_CLIP, CTE_SCALE, GOAL_SCALE, ego_values, node_rows
from sb3_colregs.envs.graph_features import IDX, LEN_SCALE, N_NODE_FEATURES, POS_SCALE, VEL_SCALE
from sb3_colregs.planning import dstar_lite

N_RULES = 6


MANOEUVRE_FEATURES = ("manoeuvre_active", "cos_manoeuvre_error", "sin_manoeuvre_error", "manoeuvre_speed_factor")
#: The extra column of ``manoeuvre_error_scale``: the course error divided by the scale, clipped to [−1, 1].
MANOEUVRE_FINE_FEATURE = "manoeuvre_error_fine"


def ego_feature_names(n_lookahead: int, n_sectors: int, manoeuvre: bool = False,
                      fine_error: bool = False) -> tuple[str, ...]:
    """Names of the ego columns for a given number of look-ahead waypoints and land sectors.

    :param n_lookahead: look-ahead waypoints.
    :param n_sectors: land-range sectors.
    :param manoeuvre: append :data:`MANOEUVRE_FEATURES`.
    :param fine_error: then also :data:`MANOEUVRE_FINE_FEATURE`.
    """
    names = ["sog", "yaw_rate", "rudder", "speed_cmd", "cte", "cos_heading_error", "sin_heading_error"]
    for i in range(n_lookahead):
        names += [f"wp{i}_x", f"wp{i}_y"]
    names += ["goal_distance", "cos_goal_bearing", "sin_goal_bearing"]
    names += [f"land_{i}" for i in range(n_sectors)]
    names += ["current_x", "current_y", "time_left"]
    if manoeuvre:
        names += list(MANOEUVRE_FEATURES)
        if fine_error:
            names.append(MANOEUVRE_FINE_FEATURE)
    return tuple(names)


# The compiled push kernel once imported, or the ImportError of the one attempt per process.
_push_kernel: Any = None


def _compiled_push() -> Any:
    """The numba kernel of :meth:`ObservationBuilder.push_state` (:mod:`sb3_colregs.envs._frame_numba`), or None:
    numba missing, or no compiled code wanted (``dstar_lite.set_default_backend("python")``): then the scalar
    Python twin runs (:mod:`sb3_colregs.envs.frame_rows`), the same values."""
    global _push_kernel
    if dstar_lite.default_backend() == "python":
        return None
    if _push_kernel is None:
        try:
            from sb3_colregs.envs import _frame_numba

            _push_kernel = _frame_numba.push_frame
        except ImportError as err:
            _push_kernel = err
    return None if isinstance(_push_kernel, ImportError) else _push_kernel


class ObservationBuilder:
    """Builds frames and keeps the sliding window.

    :param window: k, number of stacked frames.
    :param max_vessels: N_max, own ship included.
    :param n_lookahead: look-ahead waypoints of the global path in ``ego``.
    :param n_sectors: land-range sectors around the bow in ``ego``.
    :param land_range: maximum land range in m (ranges are divided by it).
    :param sensor_range: targets farther than this (m) are not observed (paper: radar 5 km).
    :param manoeuvre: the ego vector ends with :data:`MANOEUVRE_FEATURES`.
    :param confidence: add the ``confidence`` key (module docstring).
    :param manoeuvre_error_scale: with ``manoeuvre``: also :data:`MANOEUVRE_FINE_FEATURE`, the manoeuvre's course
        error over this scale (rad), clipped to [−1, 1] (0 with no manoeuvre); None: no such column.
    """

    def __init__(
        self,
        window: int = 10,
        max_vessels: int = 8,
        n_lookahead: int = 3,
        n_sectors: int = 12,
        land_range: float = 2000.0,
        sensor_range: float = 5000.0,
        manoeuvre: bool = False,
        confidence: bool = False,
        manoeuvre_error_scale: float | None = None,
    ) -> None:
        if window < 1:
            raise ValueError(f"window must be >= 1, got {window}")
        if max_vessels < 2:
            raise ValueError(f"max_vessels must be >= 2 (own ship + one target), got {max_vessels}")
        if n_lookahead < 1 or n_sectors < 1:
            raise ValueError("n_lookahead and n_sectors must be >= 1")
        if not (land_range > 0 and sensor_range > 0):
            raise ValueError("land_range and sensor_range must be > 0")
        self.window = window
        self.max_vessels = max_vessels
        self.n_lookahead = n_lookahead
        self.n_sectors = n_sectors
        self.land_range = land_range
        self.sensor_range = sensor_range
        if manoeuvre_error_scale is not None and not (manoeuvre and manoeuvre_error_scale > 0):
            raise ValueError("manoeuvre_error_scale must be > 0 and needs manoeuvre=True, got "
                             f"{manoeuvre_error_scale!r}")
        self.manoeuvre = bool(manoeuvre)
        self.confidence = bool(confidence)
        self.manoeuvre_error_scale = None if manoeuvre_error_scale is None else float(manoeuvre_error_scale)
        self.ego_names = ego_feature_names(n_lookahead, n_sectors, self.manoeuvre,
                                           self.manoeuvre_error_scale is not None)
        self.ego_dim = len(self.ego_names)
        self._window: dict[str, np.ndarray] = {}

    @property
    def observation_space(self) -> spaces.Dict:
        """The ``Dict`` observation space."""
        k, n = self.window, self.max_vessels
        boxes = {
            "nodes": spaces.Box(-np.inf, np.inf, (k, n, N_NODE_FEATURES), np.float32),
            "mask": spaces.Box(0.0, 1.0, (k, n), np.float32),
            "rules": spaces.Box(0.0, 1.0, (k, n, N_RULES), np.float32),
            "ego": spaces.Box(-np.inf, np.inf, (k, self.ego_dim), np.float32),
        }
        if self.confidence:
            boxes["confidence"] = spaces.Box(0.0, 1.0, (k, n), np.float32)
        return spaces.Dict(boxes)

    def frame(
        self,
        position: np.ndarray,
        heading: np.ndarray,
        velocity: np.ndarray,
        sog: np.ndarray,
        length: np.ndarray,
        roles: np.ndarray,
        ego: np.ndarray,
        confidence: np.ndarray | None = None,
    ) -> dict[str, np.ndarray]:
        """One frame from the vessel states (row 0 = own ship).

        :param position: (N, 2) ground positions (north, east), m.
        :param heading: (N,) headings, rad.
        :param velocity: (N, 2) ground velocities, m/s.
        :param sog: (N,) speeds over ground, m/s.
        :param length: (N,) lengths, m.
        :param roles: (N−1,) latched ``Encounter`` codes towards each target.
        :param ego: (F_ego,) ego vector (see :meth:`ego_vector`).
        :param confidence: (N−1,) confidence of each target, in [0, 1] (with ``confidence=True`` only).
        :return: dict of float32 arrays ``nodes`` (N_max, F), ``mask`` (N_max,), ``rules`` (N_max, 6), ``ego``.
        """
        c, s = np.cos(heading[0]), np.sin(heading[0])
        dp = position - position[0]
        seen = self.visible(position)
        rows = np.concatenate(([0], seen))
        m = rows.size

        nodes = np.zeros((self.max_vessels, N_NODE_FEATURES), np.float32)
        d, v = dp[rows], velocity[rows]
        nodes[:m, IDX["x"]] = (d[:, 0] * c + d[:, 1] * s) / POS_SCALE
        nodes[:m, IDX["y"]] = (d[:, 1] * c - d[:, 0] * s) / POS_SCALE
        nodes[:m, IDX["vx"]] = (v[:, 0] * c + v[:, 1] * s) / VEL_SCALE
        nodes[:m, IDX["vy"]] = (v[:, 1] * c - v[:, 0] * s) / VEL_SCALE
        rel = heading[rows] - heading[0]
        nodes[:m, IDX["cos_psi"]] = np.cos(rel)
        nodes[:m, IDX["sin_psi"]] = np.sin(rel)
        nodes[:m, IDX["speed"]] = sog[rows] / VEL_SCALE
        nodes[0, IDX["is_own"]] = 1.0
        nodes[1:m, IDX["is_target"]] = 1.0
        nodes[:m, IDX["length"]] = length[rows] / LEN_SCALE

        mask = np.zeros(self.max_vessels, np.float32)
        mask[:m] = 1.0
        rules = np.zeros((self.max_vessels, N_RULES), np.float32)
        codes = roles[seen - 1]
        has_role = codes > 0
        rules[np.arange(1, m)[has_role], codes[has_role]] = 1.0
        out = {"nodes": nodes, "mask": mask, "rules": rules, "ego": ego.astype(np.float32)}
        if self.confidence:
            if confidence is None:
                raise ValueError("confidence: the builder was made with confidence=True; pass one per target")
            conf = np.zeros(self.max_vessels, np.float32)
            conf[0] = 1.0
            conf[1:m] = confidence[seen - 1]
            out["confidence"] = conf
        return out

    def visible(self, position: np.ndarray) -> np.ndarray:
        """Rows of the targets a frame shows: the nearest N_max − 1 inside the sensor range, nearest first.

        :param position: (N, 2) ground positions (north, east), row 0 = own ship, m.
        :return: (m,) int row indices into ``position`` (all >= 1), in node order after the own ship.
        """
        dp = position - position[0]
        rng = np.hypot(dp[:, 0], dp[:, 1])
        seen = np.flatnonzero(rng[1:] <= self.sensor_range) + 1
        if seen.size > self.max_vessels - 1:
            return seen[np.argsort(rng[seen], kind="stable")[: self.max_vessels - 1]]
        return seen[np.argsort(rng[seen], kind="stable")]

    def ego_vector(
        self,
        *,
        own_position: np.ndarray,
        own_heading: float,
        sog: float,
        yaw_rate_frac: float,
        rudder_frac: float,
        speed_cmd_frac: float,
        cte: float,
        heading_error: float,
        waypoints: np.ndarray,
        goal: np.ndarray,
        land_ranges: np.ndarray,
        current: np.ndarray,
        time_left_frac: float,
        manoeuvre: tuple[float, float] | None = None,
    ) -> np.ndarray:
        """The ego vector laid out as :attr:`ego_names` (float64; cast in :meth:`frame`).

        :param own_position: (2,) own position, m.
        :param own_heading: own heading, rad.
        :param sog: own speed over ground, m/s.
        :param yaw_rate_frac: r / r_max.
        :param rudder_frac: δ / δ_max.
        :param speed_cmd_frac: last speed command mapped to [−1, 1].
        :param cte: signed cross-track error, m (+ = starboard of the path).
        :param heading_error: path course − heading, rad.
        :param waypoints: (n_lookahead, 2) next waypoints (north, east), m; repeat the last one if fewer.
        :param goal: (2,) goal position, m.
        :param land_ranges: (n_sectors,) range to land per sector, m.
        :param current: (2,) current at the own ship (north, east), m/s.
        :param time_left_frac: remaining fraction of the time limit.
        :param manoeuvre: with ``manoeuvre=True``: the active manoeuvre's ``(course − own course over ground in
            rad, speed factor)``, or None when none is active (then the columns read inactive, no course error and
            the cruise speed).
        """
        c, s = np.cos(own_heading), np.sin(own_heading)
        out = np.empty(self.ego_dim)
        out[0] = sog / VEL_SCALE
        out[1] = yaw_rate_frac
        out[2] = rudder_frac
        out[3] = speed_cmd_frac
        out[4] = np.clip(cte / CTE_SCALE, -CTE_CLIP, CTE_CLIP)
        out[5] = np.cos(heading_error)
        out[6] = np.sin(heading_error)
        w = waypoints - own_position
        k = 7 + 2 * self.n_lookahead
        out[7:k:2] = np.clip((w[:, 0] * c + w[:, 1] * s) / POS_SCALE, -GOAL_SCALE / POS_SCALE, GOAL_SCALE / POS_SCALE)
        out[8:k:2] = np.clip((w[:, 1] * c - w[:, 0] * s) / POS_SCALE, -GOAL_SCALE / POS_SCALE, GOAL_SCALE / POS_SCALE)
        g = goal - own_position
        dist = float(np.hypot(g[0], g[1]))
        out[k] = min(dist, 2 * GOAL_SCALE) / GOAL_SCALE
        if dist > 1e-9:
            out[k + 1] = (g[0] * c + g[1] * s) / dist
            out[k + 2] = (g[1] * c - g[0] * s) / dist
        else:
            out[k + 1], out[k + 2] = 1.0, 0.0
        k += 3
        out[k : k + self.n_sectors] = np.minimum(land_ranges, self.land_range) / self.land_range
        k += self.n_sectors
        out[k] = (current[0] * c + current[1] * s) / VEL_SCALE
        out[k + 1] = (current[1] * c - current[0] * s) / VEL_SCALE
        out[k + 2] = time_left_frac
        if self.manoeuvre:
            if manoeuvre is None:
                out[k + 3 : k + 7] = (0.0, 1.0, 0.0, 1.0)
            else:
                error, factor = manoeuvre
                out[k + 3 : k + 7] = (1.0, np.cos(error), np.sin(error), factor)
            if self.manoeuvre_error_scale is not None:
                out[k + 7] = 0.0 if manoeuvre is None else np.clip(manoeuvre[0] / self.manoeuvre_error_scale, -1, 1)
        return out

    def reset(self, frame: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Start a window with k copies of ``frame``; returns a fresh observation."""
        self._window = {key: np.repeat(val[None], self.window, axis=0) for key, val in frame.items()}
        return {key: val.copy() for key, val in self._window.items()}

    def push(self, frame: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Slide the window by one frame; returns a fresh observation (new arrays each call)."""
        if not self._window:
            raise RuntimeError("ObservationBuilder.push called before reset")
        out = {}
        for key, val in frame.items():
            win = self._window[key]
            if val.shape != win.shape[1:]:
                raise ValueError(f"frame[{key!r}]: expected shape {win.shape[1:]}, got {val.shape}")
            win[:-1] = win[1:]  # numpy copies overlapping slices as if through a buffer
            win[-1] = val
            out[key] = win.copy()
        return out

    def ego_values(
        self,
        *,
        own_position: np.ndarray,
        own_heading: float,
        sog: float,
        yaw_rate_frac: float,
        rudder_frac: float,
        speed_cmd_frac: float,
        cte: float,
        heading_error: float,
        waypoints: np.ndarray,
        goal: np.ndarray,
        land_ranges: Sequence[float],
        current: Sequence[float],
        time_left_frac: float,
        manoeuvre: tuple[float, float] | None = None,
    ) -> list[float]:
        """:meth:`ego_vector` as a list of floats, bit for bit, without the numpy calls on tiny arrays
        (:func:`~sb3_colregs.envs.frame_rows.ego_values`); the same arguments (``land_ranges`` and ``current`` may
        be any sequences of floats)."""
        return ego_values(
            own_position=own_position, own_heading=own_heading, sog=sog, yaw_rate_frac=yaw_rate_frac,
            rudder_frac=rudder_frac, speed_cmd_frac=speed_cmd_frac, cte=cte, heading_error=heading_error,
            waypoints=waypoints, goal=goal, land_ranges=land_ranges, land_range=self.land_range, current=current,
            time_left_frac=time_left_frac, manoeuvre=manoeuvre, with_manoeuvre=self.manoeuvre,
            manoeuvre_error_scale=self.manoeuvre_error_scale)

    def push_state(
        self,
        position: np.ndarray,
        heading: np.ndarray,
        velocity: np.ndarray,
        sog: np.ndarray,
        length: np.ndarray,
        roles: np.ndarray,
        ego: Sequence[float],
        confidence: np.ndarray | None = None,
        ranges: np.ndarray | None = None,
    ) -> dict[str, np.ndarray]:
        """``push(frame(position, …))``, bit for bit, writing the frame straight into the window.

        :param position: (N, 2) ground positions (north, east), m (row 0 = own ship).
        :param heading: (N,) headings, rad.
        :param velocity: (N, 2) ground velocities, m/s.
        :param sog: (N,) speeds over ground, m/s.
        :param length: (N,) lengths, m.
        :param roles: (N−1,) latched ``Encounter`` codes towards each target.
        :param ego: the ego vector (:meth:`ego_values` or :meth:`ego_vector`), ``ego_dim`` values.
        :param confidence: (N−1,) confidence of each target (with ``confidence=True`` only).
        :param ranges: (N−1,) ``np.hypot`` of the targets' position differences from row 0 when the caller has
            them (``World.ranges``), to skip computing them again.
        :return: a fresh observation, as :meth:`push`.
        """
        if not self._window:
            raise RuntimeError("ObservationBuilder.push_state called before reset")
        if self.confidence and confidence is None:
            raise ValueError("confidence: the builder was made with confidence=True; pass one per target")
        if len(ego) != self.ego_dim:
            raise ValueError(f"ego: expected {self.ego_dim} values ({self.ego_names}), got {len(ego)}")
        win = self._window
        kernel = _compiled_push()
        if kernel is not None:
            if ranges is None:
                dp = position - position[0]
                ranges = np.hypot(dp[:, 0], dp[:, 1])[1:]
            rel = heading - heading[0]
            seen_arr = kernel(
                np.ascontiguousarray(position, dtype=np.float64), np.ascontiguousarray(velocity, dtype=np.float64),
                np.asarray(sog, dtype=np.float64), np.asarray(length, dtype=np.float64),
                np.asarray(ranges, dtype=np.float64), np.asarray(roles, dtype=np.int64), np.cos(rel), np.sin(rel),
                float(np.cos(heading[0])), float(np.sin(heading[0])), float(self.sensor_range), self.max_vessels - 1,
                np.asarray(ego, dtype=np.float64), win["nodes"], win["mask"], win["rules"], win["ego"])
            if seen_arr.size and seen_arr[0] < 0:
                raise ValueError(f"roles: Encounter codes are < {N_RULES}, got {roles!r}")
            seen = seen_arr.tolist()
            m = len(seen) + 1
        else:
            seen, rows = node_rows(position, heading, velocity, sog, length, self.sensor_range,
                                   self.max_vessels - 1, ranges)
            m = len(rows)
            codes = roles.tolist()
            hot = [(k, codes[i - 1]) for k, i in enumerate(seen, start=1) if codes[i - 1] > 0]
            if hot and max(code for _, code in hot) >= N_RULES:
                raise ValueError(f"roles: Encounter codes are < {N_RULES}, got {roles!r}")
            for key in ("nodes", "mask", "rules", "ego"):
                arr = win[key]
                arr[:-1] = arr[1:]  # numpy copies overlapping slices as if through a buffer
            nodes, mask, rules = win["nodes"][-1], win["mask"][-1], win["rules"][-1]
            nodes[:m] = rows
            nodes[m:] = 0.0
            mask[:m] = 1.0
            mask[m:] = 0.0
            rules.fill(0.0)
            for k, code in hot:
                rules[k, code] = 1.0
            win["ego"][-1] = ego
        if self.confidence:
            conf_w = win["confidence"]
            conf_w[:-1] = conf_w[1:]
            conf = conf_w[-1]
            values = confidence.tolist()  # type: ignore[union-attr]
            conf[0] = 1.0
            conf[1:m] = [values[i - 1] for i in seen]
            conf[m:] = 0.0
        return {key: arr.copy() for key, arr in win.items()}
