"""Optimal Reciprocal Collision Avoidance (ORCA) with RVO2 semantics.

van den Berg, Guy, Lin & Manocha, "Reciprocal n-body collision avoidance", Robotics Research (ISRR 2009),
Springer Tracts in Advanced Robotics 70, 2011. For each agent, every neighbour contributes one half-plane
of permitted velocities (the ORCA line) built from the velocity obstacle truncated at the time horizon;
the new velocity is the permitted velocity closest to the preferred one inside the max-speed disc, found by
an incremental 2-D linear program. When the half-planes are infeasible, a 3-D linear program minimises the
largest penetration into them instead (the RVO2 fallback), so a velocity is always returned.

``responsibility`` is the share of the avoidance an agent takes: 0.5 is the reciprocal ORCA of the paper
(both agents adapt); 1.0 makes the agent take it all, which is what a vessel must assume of targets that do
not reciprocate (COLREGs targets follow their own rules, not ORCA).

This is a pure-Python/numpy implementation written from the paper's formulation; it handles agent–agent
constraints (land is handled by the vessel controller's waypoints, not by obstacle lines).
"""

from __future__ import annotations

import math

import numpy as np

_EPS = 1e-9


def _det(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


def orca_lines(
    position: np.ndarray,
    velocity: np.ndarray,
    radius: float,
    others_pos: np.ndarray,
    others_vel: np.ndarray,
    others_radius: np.ndarray,
    time_horizon: float,
    time_step: float,
    responsibility: float | np.ndarray = 0.5,
) -> list[tuple[float, float, float, float]]:
    """ORCA half-planes of one agent: lines ``(px, py, dx, dy)``; permitted velocities lie to the left of
    the directed line through point p with direction d.

    :param position: (2,) agent position.
    :param velocity: (2,) agent current velocity.
    :param radius: agent radius.
    :param others_pos: (M, 2) neighbour positions.
    :param others_vel: (M, 2) neighbour velocities.
    :param others_radius: (M,) neighbour radii.
    :param time_horizon: τ, the horizon of the truncated velocity obstacle (s).
    :param time_step: Δt, used when agents already overlap (resolve within one step).
    :param responsibility: share of the avoidance taken by this agent, scalar or (M,).
    """
    lines: list[tuple[float, float, float, float]] = []
    inv_th = 1.0 / time_horizon
    share = np.broadcast_to(np.asarray(responsibility, dtype=float), (others_pos.shape[0],))
    vx, vy = float(velocity[0]), float(velocity[1])
    for j in range(others_pos.shape[0]):
        rpx, rpy = float(others_pos[j, 0] - position[0]), float(others_pos[j, 1] - position[1])
        rvx, rvy = vx - float(others_vel[j, 0]), vy - float(others_vel[j, 1])
        dist_sq = rpx * rpx + rpy * rpy
        comb = radius + float(others_radius[j])
        comb_sq = comb * comb
        if dist_sq > comb_sq:
            wx, wy = rvx - inv_th * rpx, rvy - inv_th * rpy
            w_len_sq = wx * wx + wy * wy
            dot1 = wx * rpx + wy * rpy
            if dot1 < 0.0 and dot1 * dot1 > comb_sq * w_len_sq:
                # Project on the cut-off circle of the truncated cone.
                w_len = math.sqrt(w_len_sq)
                ux, uy = wx / w_len, wy / w_len
                dx, dy = uy, -ux
                s = comb * inv_th - w_len
                ux, uy = s * ux, s * uy
            else:
                # Project on the nearer leg of the cone.
                leg = math.sqrt(dist_sq - comb_sq)
                if _det(rpx, rpy, wx, wy) > 0.0:
                    dx = (rpx * leg - rpy * comb) / dist_sq
                    dy = (rpx * comb + rpy * leg) / dist_sq
                else:
                    dx = -(rpx * leg + rpy * comb) / dist_sq
                    dy = -(-rpx * comb + rpy * leg) / dist_sq
                dot2 = rvx * dx + rvy * dy
                ux, uy = dot2 * dx - rvx, dot2 * dy - rvy
        else:
            # Already overlapping: leave the overlap within one time step.
            inv_ts = 1.0 / time_step
            wx, wy = rvx - inv_ts * rpx, rvy - inv_ts * rpy
            w_len = math.hypot(wx, wy)
            if w_len < _EPS:  # coincident centres and velocities: any direction, pick one deterministically
                wx, wy, w_len = 1.0, 0.0, 1.0
            ux, uy = wx / w_len, wy / w_len
            dx, dy = uy, -ux
            s = comb * inv_ts - w_len
            ux, uy = s * ux, s * uy
        k = float(share[j])
        lines.append((vx + k * ux, vy + k * uy, dx, dy))
    return lines


def _lp1(lines, no, radius, opt, direction_opt):
    px, py, dx, dy = lines[no]
    dot = px * dx + py * dy
    disc = dot * dot + radius * radius - (px * px + py * py)
    if disc < 0.0:
        return None  # the max-speed disc misses this line entirely
    sq = math.sqrt(disc)
    t_left, t_right = -dot - sq, -dot + sq
    for i in range(no):
        qx, qy, ex, ey = lines[i]
        denom = _det(dx, dy, ex, ey)
        numer = _det(ex, ey, px - qx, py - qy)
        if abs(denom) <= _EPS:
            if numer < 0.0:
                return None  # parallel and pointing away: infeasible
            continue
        t = numer / denom
        if denom >= 0.0:
            t_right = min(t_right, t)
        else:
            t_left = max(t_left, t)
        if t_left > t_right:
            return None
    if direction_opt:
        t = t_right if opt[0] * dx + opt[1] * dy > 0.0 else t_left
    else:
        t = dx * (opt[0] - px) + dy * (opt[1] - py)
        t = min(max(t, t_left), t_right)
    return (px + t * dx, py + t * dy)


def _lp2(lines, radius, opt, direction_opt):
    if direction_opt:
        result = (opt[0] * radius, opt[1] * radius)
    elif opt[0] * opt[0] + opt[1] * opt[1] > radius * radius:
        n = math.hypot(opt[0], opt[1])
        result = (opt[0] / n * radius, opt[1] / n * radius)
    else:
        result = (opt[0], opt[1])
    for i, (px, py, dx, dy) in enumerate(lines):
        if _det(dx, dy, px - result[0], py - result[1]) > 0.0:
            new = _lp1(lines, i, radius, opt, direction_opt)
            if new is None:
                return i, result
            result = new
    return len(lines), result


def _lp3(lines, begin, radius, result):
    distance = 0.0
    for i in range(begin, len(lines)):
        px, py, dx, dy = lines[i]
        if _det(dx, dy, px - result[0], py - result[1]) > distance:
            proj = []
            for j in range(i):
                qx, qy, ex, ey = lines[j]
                determinant = _det(dx, dy, ex, ey)
                if abs(determinant) <= _EPS:
                    if dx * ex + dy * ey > 0.0:
                        continue  # same direction: line j is implied by line i
                    lx, ly = 0.5 * (px + qx), 0.5 * (py + qy)
                else:
                    t = _det(ex, ey, px - qx, py - qy) / determinant
                    lx, ly = px + t * dx, py + t * dy
                nx, ny = ex - dx, ey - dy
                n = math.hypot(nx, ny)
                proj.append((lx, ly, nx / n, ny / n))
            fail, new = _lp2(proj, radius, (-dy, dx), True)
            if fail == len(proj):
                result = new
            distance = _det(dx, dy, px - result[0], py - result[1])
    return result


def solve_orca(lines: list[tuple[float, float, float, float]], preferred: np.ndarray, max_speed: float) -> np.ndarray:
    """Velocity closest to ``preferred`` inside the max-speed disc satisfying all half-planes (least-violation
    fallback when infeasible).

    :param lines: ORCA lines from :func:`orca_lines`.
    :param preferred: (2,) preferred velocity.
    :param max_speed: radius of the velocity disc.
    :return: (2,) new velocity.
    """
    opt = (float(preferred[0]), float(preferred[1]))
    fail, result = _lp2(lines, max_speed, opt, False)
    if fail < len(lines):
        result = _lp3(lines, fail, max_speed, result)
    return np.array(result)


def orca_velocities(
    positions: np.ndarray,
    velocities: np.ndarray,
    radii: np.ndarray,
    preferred_velocities: np.ndarray,
    max_speeds: np.ndarray,
    time_horizon: float,
    time_step: float,
    responsibility: float = 0.5,
) -> np.ndarray:
    """New collision-avoiding velocities of every agent (one ORCA step for all agents at once).

    :param positions: (n, 2) agent positions.
    :param velocities: (n, 2) current velocities.
    :param radii: (n,) agent radii.
    :param preferred_velocities: (n, 2) preferred velocities.
    :param max_speeds: (n,) speed limits.
    :param time_horizon: τ > 0 of the velocity obstacles, s.
    :param time_step: Δt > 0, s.
    :param responsibility: share of the avoidance each agent takes (0.5 = reciprocal ORCA).
    :return: (n, 2) new velocities.
    """
    positions = np.asarray(positions, dtype=float)
    velocities = np.asarray(velocities, dtype=float)
    preferred_velocities = np.asarray(preferred_velocities, dtype=float)
    radii = np.broadcast_to(np.asarray(radii, dtype=float), (positions.shape[0],))
    max_speeds = np.broadcast_to(np.asarray(max_speeds, dtype=float), (positions.shape[0],))
    n = positions.shape[0]
    checks = (("positions", positions), ("velocities", velocities), ("preferred_velocities", preferred_velocities))
    for name, arr in checks:
        if arr.shape != (n, 2):
            raise ValueError(f"{name} must have shape ({n}, 2), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} contains NaN or inf")
    if np.any(radii < 0) or np.any(max_speeds < 0):
        raise ValueError("radii and max_speeds must be >= 0")
    if not (time_horizon > 0 and time_step > 0):
        raise ValueError(f"time_horizon and time_step must be > 0, got {time_horizon}, {time_step}")
    if not 0.0 <= responsibility <= 1.0:
        raise ValueError(f"responsibility must be in [0, 1], got {responsibility}")
    out = np.empty((n, 2))
    idx = np.arange(n)
    for i in range(n):
        others = idx != i
        lines = orca_lines(
            positions[i], velocities[i], float(radii[i]), positions[others], velocities[others], radii[others],
            time_horizon, time_step, responsibility,
        )
        out[i] = solve_orca(lines, preferred_velocities[i], float(max_speeds[i]))
    return out
