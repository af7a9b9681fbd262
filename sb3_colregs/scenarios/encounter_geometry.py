"""Collision-course geometry: place a target so that a straight-line encounter has a chosen CPA.

With both ships on straight tracks at constant speed, the target's position relative to the own ship
(OS) is p(t) = p0 + v t, v = v_TS − v_OS. The closest point of approach (``docs/reference/colregs.md``:
TCPA = −(p0·v)/|v|², DCPA = |p0 × v|/|v|) is at t_cpa with range d_cpa exactly when

    p(t_cpa) = d_cpa · n,   n ⊥ v, |n| = 1   ⇒   p0 = d_cpa · n − v · t_cpa.

The sign of n (which side the target passes on) is chosen by ``side``, defined from the OS's point of
view at the CPA: side = +1 puts the target to starboard of the OS bow line at the CPA (cross(h, n) > 0,
h = OS heading unit vector), side = −1 to port. When v is perpendicular to the OS course (n parallel
to h, e.g. a crossing target that has the OS's north speed) the starboard/port split is undefined and
side = +1 means the target is *ahead* of the OS at the CPA (passes ahead), −1 astern.
"""

from __future__ import annotations

import numpy as np

#: |v_rel| below this (m/s) has no CPA (TCPA = 0 by convention): placement is impossible.
MIN_REL_SPEED: float = 1e-6


def place_on_collision_course(
    own_pos: np.ndarray | tuple[float, float],
    own_course: float,
    own_speed: float,
    ts_course: float | np.ndarray,
    ts_speed: float | np.ndarray,
    t_cpa: float | np.ndarray,
    d_cpa: float | np.ndarray = 0.0,
    side: int | np.ndarray = 1,
) -> np.ndarray:
    """Initial target position(s) giving a prescribed CPA with the own ship on straight tracks.

    ``ts_course``, ``ts_speed``, ``t_cpa``, ``d_cpa`` and ``side`` broadcast against each other, so one
    call places many targets.

    :param own_pos: OS position (north, east) in m at t = 0.
    :param own_course: OS course over ground in rad.
    :param own_speed: OS speed over ground in m/s.
    :param ts_course: target course(s) over ground in rad.
    :param ts_speed: target speed(s) over ground in m/s.
    :param t_cpa: time(s) of the CPA in s (> 0 for an encounter in the future).
    :param d_cpa: CPA distance(s) in m (>= 0).
    :param side: +1 / −1 per target, see the module docstring.
    :return: (..., 2) target position(s) at t = 0 (shape of the broadcast inputs plus 2).
    :raises ValueError: for negative d_cpa or t_cpa, side not ±1, or a relative speed below
        :data:`MIN_REL_SPEED` (parallel tracks at equal speed have no CPA).
    """
    ts_course, ts_speed, t_cpa, d_cpa, side = np.broadcast_arrays(
        np.asarray(ts_course, dtype=np.float64),
        np.asarray(ts_speed, dtype=np.float64),
        np.asarray(t_cpa, dtype=np.float64),
        np.asarray(d_cpa, dtype=np.float64),
        np.asarray(side, dtype=np.float64),
    )
    for name, arr in (("ts_course", ts_course), ("ts_speed", ts_speed), ("t_cpa", t_cpa), ("d_cpa", d_cpa)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name}: must be finite")
    if np.any(d_cpa < 0.0):
        raise ValueError(f"d_cpa: must be >= 0, got min {d_cpa.min():g}")
    if np.any(t_cpa < 0.0):
        raise ValueError(f"t_cpa: must be >= 0, got min {t_cpa.min():g}")
    if np.any(np.abs(side) != 1.0):
        raise ValueError("side: must be +1 or -1")
    own = np.asarray(own_pos, dtype=np.float64)
    h = np.array([np.cos(own_course), np.sin(own_course)])
    v_rel = np.stack(
        [ts_speed * np.cos(ts_course) - own_speed * h[0], ts_speed * np.sin(ts_course) - own_speed * h[1]], axis=-1
    )
    speed = np.linalg.norm(v_rel, axis=-1)
    if np.any(speed < MIN_REL_SPEED):
        raise ValueError(
            f"ts_speed/ts_course: relative speed {speed.min():.3g} m/s < {MIN_REL_SPEED} m/s, the tracks have no CPA"
        )
    # Unit normal to v_rel rotated +90° (clockwise in NED: (n, e) -> (-e, n)).
    n_cw = np.stack([-v_rel[..., 1], v_rel[..., 0]], axis=-1) / speed[..., None]
    starboard = h[0] * n_cw[..., 1] - h[1] * n_cw[..., 0]  # cross(h, n_cw) > 0 ⇔ n_cw is to starboard
    ahead = n_cw @ h
    degenerate = np.abs(starboard) < 1e-9
    flip = np.where(degenerate, ahead < 0.0, starboard < 0.0)
    n = np.where(flip[..., None], -n_cw, n_cw) * side[..., None]
    return own + d_cpa[..., None] * n - v_rel * t_cpa[..., None]
