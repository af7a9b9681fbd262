"""The recorded trajectory of one episode: the exchange format between the world, the rollout
helper, the compliance scorer, the metrics and the plots."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Trajectory:
    """Time histories of every vessel of one episode. Vessel 0 is the own ship (OS).

    All arrays are float64, NED metres / radians / seconds (``docs/design.md``).

    :param time: (T,) sample times in s, strictly increasing.
    :param position: (T, N, 2) ground positions (north, east) in m.
    :param heading: (T, N) headings ψ in rad, clockwise from north, wrapped to [-π, π).
    :param course: (T, N) courses over ground χ in rad (heading plus drift from the current).
    :param speed: (T, N) speeds over ground in m/s.
    :param length: (N,) vessel lengths in m (used for the collision radius and domain scaling).
    :param names: optional vessel names for plots and reports.
    """

    time: np.ndarray
    position: np.ndarray
    heading: np.ndarray
    course: np.ndarray
    speed: np.ndarray
    length: np.ndarray
    names: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        t = self.time.shape[0]
        n = self.length.shape[0]
        expected = {
            "time": (t,),
            "position": (t, n, 2),
            "heading": (t, n),
            "course": (t, n),
            "speed": (t, n),
        }
        for name, shape in expected.items():
            arr = getattr(self, name)
            if arr.shape != shape:
                raise ValueError(f"Trajectory.{name} has shape {arr.shape}, expected {shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"Trajectory.{name} contains NaN or inf")
        if t > 1 and not np.all(np.diff(self.time) > 0):
            raise ValueError("Trajectory.time must be strictly increasing")

    @property
    def n_steps(self) -> int:
        """Number of samples T."""
        return int(self.time.shape[0])

    @property
    def n_vessels(self) -> int:
        """Number of vessels N (own ship included)."""
        return int(self.length.shape[0])

    @property
    def ground_velocity(self) -> np.ndarray:
        """(T, N, 2) ground velocity (north, east) in m/s from course and speed over ground."""
        return self.speed[..., None] * np.stack([np.cos(self.course), np.sin(self.course)], axis=-1)
