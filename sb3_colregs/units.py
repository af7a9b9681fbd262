"""Unit conversions, angle conventions and the number checks shared by every module.

Conventions (``docs/design.md``): NED frame with x = north, y = east in metres; headings and courses in
radians clockwise from north wrapped to [-π, π); relative bearings in [0, 2π). Degrees, knots and
nautical miles appear only at the edges (scenario files, reports).
"""

from __future__ import annotations

import math
from numbers import Real

import numpy as np

#: One international nautical mile in metres.
NM: float = 1852.0
#: One knot in m/s.
KNOT: float = 1852.0 / 3600.0


def deg2rad(deg: float | np.ndarray) -> float | np.ndarray:
    """Degrees to radians (no wrapping)."""
    return np.deg2rad(deg) if isinstance(deg, np.ndarray) else math.radians(deg)


def wrap_to_pi(angle: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle (rad) to [-π, π).

    :param angle: scalar or array of angles in radians.
    :return: the wrapped angle, same type and shape.
    """
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi if isinstance(angle, np.ndarray) else (
        (angle + math.pi) % (2.0 * math.pi) - math.pi
    )


def wrap_to_2pi(angle: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle (rad) to [0, 2π) (used for relative bearings)."""
    return np.mod(angle, 2.0 * np.pi) if isinstance(angle, np.ndarray) else angle % (2.0 * math.pi)


def check_positive(name: str, value: float) -> float:
    """``value`` as a float, or a ``ValueError`` naming ``name`` unless it is a finite real number > 0.

    :param name: the option's name, for the message.
    :param value: the value to check (bools are rejected: ``True`` is not a length).
    :return: ``float(value)``.
    """
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")
    return float(value)


def check_nonnegative(name: str, value: float) -> float:
    """``value`` as a float, or a ``ValueError`` naming ``name`` unless it is a finite real number >= 0.

    :param name: the option's name, for the message.
    :param value: the value to check (bools are rejected, as in :func:`check_positive`).
    :return: ``float(value)``.
    """
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value) or value < 0:
        raise ValueError(f"{name}: must be a finite number >= 0, got {value!r}")
    return float(value)
