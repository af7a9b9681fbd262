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
        # Scalar loop over the few vessels (a third of the six numpy calls' time); the mask is built only when due.
        replanned = self.replanned.tolist()
        if not (len(replanned) == ranges.size == dcpa.size == tcpa.size):
            raise ValueError(f"ranges, dcpa and tcpa must have one entry per vessel ({len(replanned)}), got "
                             f"{ranges.size}, {dcpa.size} and {tcpa.size}")
        any_danger = False
        kept = []
        r_colregs, d_safe = self.r_colregs, self.d_safe
        for was, t, r, d in zip(replanned, tcpa.tolist(), ranges.tolist(), dcpa.tolist()):
            closing = t > 0
            was = was and closing  # a vessel that is past may trigger again on a new approach
            kept.append(was)
            if closing and r < r_colregs and d < d_safe and not was:
                any_danger = True
        if kept != replanned:
            self.replanned[:] = kept
        self.risk_time = self.risk_time + self.dt if any_danger else 0.0
        if self.risk_time < self.replan_time:
            return None
        return (tcpa > 0) & (ranges < r_colregs) & (dcpa < d_safe) & ~self.replanned

    def mark_replanned(self, ids: list[int]) -> None:
        """Record a replan around ``ids``: they do not trigger again until past."""
        self.replanned[ids] = True

    def restart(self) -> None:
        """Restart the danger clock (after a replan was attempted)."""
        self.risk_time = 0.0
