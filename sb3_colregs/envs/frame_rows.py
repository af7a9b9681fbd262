"""Scalar twins of :meth:`ObservationBuilder.frame <sb3_colregs.envs.observation.ObservationBuilder.frame>` and
:meth:`~sb3_colregs.envs.observation.ObservationBuilder.ego_vector`: one frame as plain Python rows.

The numpy builder spends ~60 µs on a 5-vessel frame, almost all of it in the fixed cost of ~40 numpy calls on
arrays of 2–8 elements; these functions do the same arithmetic on Python floats (~10 µs) and return lists that
:meth:`~sb3_colregs.envs.observation.ObservationBuilder.push_state` writes straight into the observation window.

Bit-identical to the numpy builder (``tests/test_frame_rows.py`` compares both on random states): every
arithmetic operation is the same IEEE double operation in the same order (no fused multiply-add in either), the
clips are ``min``/``max`` (equal to ``np.clip`` for every double, NaN and signed zeros included), and the
transcendental functions (cos, sin, hypot) stay numpy calls with the same shapes as in the numpy builder, so that
they are numpy's own elementwise loops whatever the machine's SIMD dispatch (Python's ``math.hypot`` differs from
``np.hypot`` in the last bit for ~0.6 % of inputs).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sb3_colregs.envs.graph_features import LEN_SCALE, POS_SCALE, VEL_SCALE

__all__ = ["EGO_CLIP", "ego_values", "node_rows", "visible_rows"]

# The ego scales (kept equal to observation.py's: the test compares the two builders column by column).
GOAL_SCALE = 10_000.0  # m
CTE_SCALE = 200.0  # m
CTE_CLIP = 5.0  # in CTE_SCALE units
#: Clip of the look-ahead waypoint coordinates, in POS_SCALE units.
EGO_CLIP = GOAL_SCALE / POS_SCALE


def visible_rows(ranges: Sequence[float], sensor_range: float, max_targets: int) -> list[int]:
    """Rows (>= 1) of the targets a frame shows: the nearest ``max_targets`` within ``sensor_range``, nearest first
    (ties in input order, as numpy's stable argsort).

    :param ranges: range of each target (fleet rows 1, 2, …), m.
    :param sensor_range: targets farther than this are not shown, m.
    :param max_targets: N_max − 1.
    """
    seen = [j for j, r in enumerate(ranges, start=1) if r <= sensor_range]
    seen.sort(key=lambda j: ranges[j - 1])  # list.sort is stable
    return seen[:max_targets]


def node_rows(
    position: np.ndarray,
    heading: np.ndarray,
    velocity: np.ndarray,
    sog: np.ndarray,
    length: np.ndarray,
    sensor_range: float,
    max_targets: int,
    ranges: np.ndarray | None = None,
) -> tuple[list[int], list[tuple[float, ...]]]:
    """The node rows of one frame (own ship first), as the numpy builder computes them.

    :param position: (N, 2) ground positions (north, east), row 0 = own ship, m.
    :param heading: (N,) headings, rad.
    :param velocity: (N, 2) ground velocities, m/s.
    :param sog: (N,) speeds over ground, m/s.
    :param length: (N,) lengths, m.
    :param sensor_range: targets farther than this are not shown, m.
    :param max_targets: N_max − 1.
    :param ranges: (N − 1,) ``np.hypot`` of the targets' position differences from row 0, if the caller has them
        (``World.ranges``: the same doubles); computed here otherwise.
    :return: the fleet rows shown after the own ship (nearest first) and one tuple of
        :data:`~sb3_colregs.envs.graph_features.NODE_FEATURES` per shown vessel, own ship first.
    """
    if ranges is None:
        dp = position - position[0]
        ranges = np.hypot(dp[:, 0], dp[:, 1])[1:]
    seen = visible_rows(ranges.tolist(), sensor_range, max_targets)
    rows = [0, *seen]
    h = heading.tolist()
    h0 = h[0]
    c, s = float(np.cos(heading[0])), float(np.sin(heading[0]))
    rel = np.array([h[i] - h0 for i in rows])
    cos_rel, sin_rel = np.cos(rel).tolist(), np.sin(rel).tolist()
    p, v, sp, ln = position.tolist(), velocity.tolist(), sog.tolist(), length.tolist()
    n0, e0 = p[0]
    out = []
    for k, i in enumerate(rows):
        (pn, pe), (v0, v1) = p[i], v[i]
        d0, d1 = pn - n0, pe - e0
        out.append((
            (d0 * c + d1 * s) / POS_SCALE, (d1 * c - d0 * s) / POS_SCALE,
            (v0 * c + v1 * s) / VEL_SCALE, (v1 * c - v0 * s) / VEL_SCALE,
            cos_rel[k], sin_rel[k], sp[i] / VEL_SCALE,
            1.0 if k == 0 else 0.0, 0.0 if k == 0 else 1.0, ln[i] / LEN_SCALE,
        ))
    return seen, out


def ego_values(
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
    land_range: float,
    current: Sequence[float],
    time_left_frac: float,
    manoeuvre: tuple[float, float] | None = None,
    with_manoeuvre: bool = False,
    manoeuvre_error_scale: float | None = None,
) -> list[float]:
    """The ego vector as a list, equal to ``ObservationBuilder.ego_vector(...).tolist()``.

    The keyword arguments are :meth:`~sb3_colregs.envs.observation.ObservationBuilder.ego_vector`'s, plus

    :param land_range: the builder's maximum land range, m.
    :param with_manoeuvre: the builder's ``manoeuvre`` flag (append the four manoeuvre columns).
    :param manoeuvre_error_scale: the builder's ``manoeuvre_error_scale`` (then the fine course-error column).
    """
    c, s = float(np.cos(own_heading)), float(np.sin(own_heading))
    # Clips as conditional expressions (np.clip's values, NaN and -0.0 included; a third of min(max()) time).
    x = cte / CTE_SCALE
    x = -CTE_CLIP if x < -CTE_CLIP else (CTE_CLIP if x > CTE_CLIP else x)
    out = [sog / VEL_SCALE, yaw_rate_frac, rudder_frac, speed_cmd_frac, x,
           float(np.cos(heading_error)), float(np.sin(heading_error))]
    pn, pe = float(own_position[0]), float(own_position[1])
    for wn, we in waypoints.tolist():
        w0, w1 = wn - pn, we - pe
        x = (w0 * c + w1 * s) / POS_SCALE
        y = (w1 * c - w0 * s) / POS_SCALE
        out.append(-EGO_CLIP if x < -EGO_CLIP else (EGO_CLIP if x > EGO_CLIP else x))
        out.append(-EGO_CLIP if y < -EGO_CLIP else (EGO_CLIP if y > EGO_CLIP else y))
    g0, g1 = float(goal[0]) - pn, float(goal[1]) - pe
    dist = float(np.hypot(g0, g1))
    out.append(min(dist, 2 * GOAL_SCALE) / GOAL_SCALE)
    if dist > 1e-9:
        out += [(g0 * c + g1 * s) / dist, (g1 * c - g0 * s) / dist]
    else:
        out += [1.0, 0.0]
    if isinstance(land_ranges, np.ndarray):
        land_ranges = land_ranges.tolist()
    # min(r, L) / L without the min() calls: r / L, or L / L == 1.0 beyond L (NaN stays NaN, as in np.minimum).
    out += [1.0 if r > land_range else r / land_range for r in land_ranges]
    cn, ce = float(current[0]), float(current[1])
    out += [(cn * c + ce * s) / VEL_SCALE, (ce * c - cn * s) / VEL_SCALE, time_left_frac]
    if with_manoeuvre:
        if manoeuvre is None:
            out += [0.0, 1.0, 0.0, 1.0]
        else:
            error, factor = manoeuvre
            out += [1.0, float(np.cos(error)), float(np.sin(error)), factor]
        if manoeuvre_error_scale is not None:
            out.append(0.0 if manoeuvre is None else min(max(manoeuvre[0] / manoeuvre_error_scale, -1.0), 1.0))
    return out
