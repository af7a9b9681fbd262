"""When to replan around predicted targets: a sustained small DCPA (paper Sec. 3.5, global–local feedback).

A vessel is *dangerous* while it is closing (TCPA > 0), inside the COLREGs range and its DCPA is below the safe
distance. When some dangerous vessel has been present for ``replan_time`` seconds in a row, the monitor asks for
one replan around the predicted tracks of the dangerous vessels; each vessel triggers at most once until it is
past (TCPA <= 0), since a replan costs 0.1–1 s of planner time. The rule is role-agnostic by design of the paper.
"""

from __future__ import annotations

import numpy as np

from sb3_colregs.units import check_positive

__all__ = ["RiskMonitor"]


class RiskMonitor:
    """Sustained-risk trigger; see the module docstring.

    :param replan_time: s of sustained danger before a replan.
    :param d_safe: DCPA below which a closing vessel is dangerous, m.
    :param r_colregs: range inside which a vessel can be dangerous, m.
    :param dt: s between :meth:`update` calls (the decision period).
    """

    def __init__(self, replan_time: float, d_safe: float, r_colregs: float, dt: float) -> None:
        self.replan_time = check_positive("replan_time", replan_time)
        self.d_safe = check_positive("d_safe", d_safe)
        self.r_colregs = check_positive("r_colregs", r_colregs)
        self.dt = check_positive("dt", dt)
        self.reset(0)

    def reset(self, n_vessels: int) -> None:
        """Start an episode with ``n_vessels`` other vessels."""
        self.risk_time = 0.0
        self.replanned = np.zeros(n_vessels, dtype=bool)

    def update(self, ranges: np.ndarray, dcpa: np.ndarray, tcpa: np.ndarray) -> np.ndarray | None:
        """Advance by one decision period.

        :return: the (m,) mask of dangerous vessels when a replan is due, else None.
        """
        closing = tcpa > 0
        self.replanned &= closing  # a vessel that is past may trigger again on a new approach
        danger = closing & (ranges < self.r_colregs) & (dcpa < self.d_safe)
        danger &= ~self.replanned
        self.risk_time = self.risk_time + self.dt if danger.any() else 0.0
        return danger if self.risk_time >= self.replan_time else None

    def mark_replanned(self, ids: list[int]) -> None:
        """Record a replan around ``ids``: they do not trigger again until past."""
        self.replanned[ids] = True

    def restart(self) -> None:
        """Restart the danger clock (after a replan was attempted)."""
        self.risk_time = 0.0
