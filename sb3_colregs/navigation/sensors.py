"""The own ship's radar as the navigation stack sees it: periodic noisy position fixes of nearby vessels.

A fix is taken once per ``period`` of every vessel within ``max_range`` (Gaussian position noise of σ ``std`` per
axis, drawn from the generator the caller passes: the env's ``np_random``). The defaults follow the NTNU
colav-simulator radar (σ 8 m, ``docs/reference/vessels.md``). The true velocities ride along with each fix: the
EKF uses them only to initialise a new track, as a tracker would from its first two fixes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sb3_colregs.units import check_positive

__all__ = ["Radar", "RadarFix"]


@dataclass(frozen=True)
class RadarFix:
    """One radar sweep.

    :param ids: indices of the detected vessels among the other vessels (as in ``World.relative(ship).rows``).
    :param position: (k, 2) noisy positions (north, east), m.
    :param velocity: (k, 2) true ground velocities, m/s (track initialisation only).
    """

    ids: list[int]
    position: np.ndarray
    velocity: np.ndarray


class Radar:
    """Periodic position fixes; see the module docstring.

    :param period: s between sweeps.
    :param std: σ of the position noise per axis, m.
    :param max_range: detection range, m.
    """

    def __init__(self, period: float, std: float, max_range: float) -> None:
        self.period = check_positive("period", period)
        self.std = check_positive("std", std)
        self.max_range = check_positive("max_range", max_range)
        self._next_fix = 0.0

    def reset(self) -> None:
        """Start a new episode: the next call to :meth:`sweep` takes a fix."""
        self._next_fix = 0.0

    def due(self, time: float) -> bool:
        """Whether :meth:`sweep` at ``time`` would take a fix (given at least one other vessel)."""
        return time + 1e-9 >= self._next_fix

    def sweep(
        self, time: float, ranges: np.ndarray, position: np.ndarray, velocity: np.ndarray, rng: np.random.Generator
    ) -> RadarFix | None:
        """A fix if a sweep is due at ``time``, else None (and nothing is drawn from ``rng``).

        :param time: simulation time, s.
        :param ranges: (m,) ranges of the other vessels, m.
        :param position: (m, 2) their true positions, m.
        :param velocity: (m, 2) their true ground velocities, m/s.
        :param rng: the source of the noise.
        """
        if ranges.size == 0 or time + 1e-9 < self._next_fix:
            return None
        seen = np.flatnonzero(ranges <= self.max_range)
        if seen.size:
            pos = position[seen]
            fix = RadarFix(seen.tolist(), pos + rng.normal(0.0, self.std, pos.shape), velocity[seen])
        else:  # an empty sweep still advances the trackers' clocks
            fix = RadarFix([], np.zeros((0, 2)), np.zeros((0, 2)))
        self._next_fix = time + self.period
        return fix
