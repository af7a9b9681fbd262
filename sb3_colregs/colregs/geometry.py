"""Closest-point-of-approach geometry and bearing helpers (vectorised numpy).

Conventions (``docs/design.md``, ``docs/reference/colregs.md``): NED frame, x = north, y = east (m); courses and
headings in rad clockwise from north; relative bearing β of a target ship (TS) from the own ship's (OS)
bow in [0, 2π); contact angle α = bearing of the OS from the TS bow, also in [0, 2π).

CPA (``docs/reference/colregs.md``, as used for the IMO MSC.192(79) radar tracking test scenarios):
with p = p_TS − p_OS and v = v_TS − v_OS, TCPA = −(p·v)/|v|², DCPA = |p + TCPA·v| = |p × v|/|v|;
|v| = 0 ⇒ TCPA = 0, DCPA = |p|.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

_TWO_PI = 2.0 * np.pi


def velocity(course: ArrayLike, speed: ArrayLike) -> np.ndarray:
    """Ground velocity (north, east) from course and speed over ground.

    :param course: course(s) χ in rad, any shape S.
    :param speed: speed(s) in m/s, broadcastable with ``course``.
    :return: array of shape S + (2,) in m/s.
    """
    course = np.asarray(course, dtype=np.float64)
    speed = np.asarray(speed, dtype=np.float64)
    return np.stack(np.broadcast_arrays(speed * np.cos(course), speed * np.sin(course)), axis=-1)


def cpa(rel_pos: ArrayLike, rel_vel: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Distance and time to the closest point of approach.

    :param rel_pos: (..., 2) target position minus own position (north, east), m.
    :param rel_vel: (..., 2) target velocity minus own velocity, m/s; broadcastable with ``rel_pos``.
    :return: ``(dcpa, tcpa)`` with the broadcast leading shape; DCPA in m (≥ 0), TCPA in s (negative
        when the CPA lies in the past, i.e. the vessels are opening). For |v| = 0 (no relative motion)
        TCPA = 0 and DCPA = |p|.
    """
    p = np.asarray(rel_pos, dtype=np.float64)
    v = np.asarray(rel_vel, dtype=np.float64)
    if p.shape[-1:] != (2,) or v.shape[-1:] != (2,):
        raise ValueError(f"cpa: last axis must have length 2 (north, east), got {p.shape} and {v.shape}")
    pn, pe = p[..., 0], p[..., 1]
    vn, ve = v[..., 0], v[..., 1]
    vv = vn * vn + ve * ve
    moving = vv > 0.0
    safe_vv = np.where(moving, vv, 1.0)
    tcpa = np.where(moving, -(pn * vn + pe * ve) / safe_vv, 0.0)
    # |p × v| / |v| is exact for the perpendicular miss distance and avoids the cancellation of
    # |p + t v| when p and t v are large and nearly opposite.
    dcpa = np.where(moving, np.abs(pn * ve - pe * vn) / np.sqrt(safe_vv), np.hypot(pn, pe))
    return dcpa, tcpa


def relative_bearing(own_pos: ArrayLike, own_heading: ArrayLike, ts_pos: ArrayLike) -> np.ndarray:
    """Relative bearing β of a target from the own ship's bow, clockwise, in [0, 2π).

    :param own_pos: (..., 2) own position (north, east), m.
    :param own_heading: (...) own heading (or course) in rad, broadcastable with the leading shape.
    :param ts_pos: (..., 2) target position(s), broadcastable with ``own_pos``.
    :return: β in rad, shape of the broadcast leading dimensions. A target at the own position gets
        the bearing of the zero vector, atan2(0, 0) − ψ.
    """
    d = np.asarray(ts_pos, dtype=np.float64) - np.asarray(own_pos, dtype=np.float64)
    theta = np.arctan2(d[..., 1], d[..., 0])
    return np.mod(theta - np.asarray(own_heading, dtype=np.float64), _TWO_PI)


def contact_angle(own_pos: ArrayLike, ts_pos: ArrayLike, ts_heading: ArrayLike) -> np.ndarray:
    """Contact angle α: bearing of the own ship seen from the target's bow, clockwise, in [0, 2π).

    Equal to :func:`relative_bearing` with the roles of the two ships swapped.

    :param own_pos: (..., 2) own position (north, east), m.
    :param ts_pos: (..., 2) target position(s), broadcastable with ``own_pos``.
    :param ts_heading: (...) target heading (or course) in rad.
    :return: α in rad, shape of the broadcast leading dimensions.
    """
    return relative_bearing(ts_pos, ts_heading, own_pos)
