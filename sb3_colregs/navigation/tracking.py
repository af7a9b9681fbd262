"""Target tracking for the navigation stack: radar fixes fused by the EKF multi-target tracker, on demand.

The fixes are queued and fused only when a prediction is asked for (a risk replan). The filter is deterministic
given its fixes, so this gives the same estimates as fusing every fix at once, without paying ~0.4 ms per fix on
the many steps that never need a prediction.
"""

from __future__ import annotations

import numpy as np

from sb3_colregs.navigation.sensors import RadarFix
from sb3_colregs.planning.ekf import MultiTargetTracker
from sb3_colregs.units import check_positive

__all__ = ["TargetTracking"]


class TargetTracking:
    """Constant-velocity EKF tracks of the vessels the radar sees.

    :param period: s between radar sweeps (the filter's time step).
    :param meas_std: σ of a position fix per axis, m.
    """

    def __init__(self, period: float, meas_std: float) -> None:
        self.period = check_positive("period", period)
        self.meas_std = check_positive("meas_std", meas_std)
        self.reset()

    def reset(self) -> None:
        """Drop every track and queued fix."""
        self.tracker = MultiTargetTracker("cv", meas_std=self.meas_std)
        self._pending: list[RadarFix] = []

    def __len__(self) -> int:
        return len(self.tracker)

    def add(self, fix: RadarFix) -> None:
        """Queue one sweep."""
        self._pending.append(fix)

    def fuse(self) -> None:
        """Run the filter over the queued sweeps (one predict + update per sweep)."""
        for fix in self._pending:
            if len(self.tracker):
                self.tracker.predict(self.period)
            if fix.ids:
                self.tracker.update(fix.ids, fix.position, velocity=fix.velocity)
        self._pending.clear()

    def predict_positions(self, horizon: float, step: float) -> tuple[list[int], np.ndarray, np.ndarray]:
        """Track ids and positions predicted over ``horizon`` s every ``step`` s (``MultiTargetTracker``)."""
        return self.tracker.predict_positions(horizon, step)
