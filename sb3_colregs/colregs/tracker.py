"""Role latching per target: a responsibility, once assigned, holds until the target is past and clear.

COLREGs Rule 13(d): a change of bearing does not release an overtaking vessel from her duty "until
she is finally past and clear"; the same reasoning is applied to every role so that the own ship's
duty towards a target cannot flip (give-way ↔ stand-on) half-way through an encounter as the
geometry changes under a manoeuvre (``docs/reference/colregs.md``: latch the role per target, with
entry/exit hysteresis).

State machine per target (vectorised over targets):

- **armed, no role** → **latched** when :func:`~sb3_colregs.colregs.encounters.classify` returns a
  role (closing, DCPA < d_risk, range < r_colregs; the Rule 14(c) head-on band included, since it is part of
  the classification table both :class:`RoleTracker` and :func:`latch_intervals` read). The latched role
  never changes while latched.
- **latched** → **cleared** when the target is past and clear: TCPA ≤ 0 and range >
  ``clear_factor``·R_min_eff (R_min plus the size margin of the pair), or when it is beyond the re-arm
  range (it left the encounter zone).
- **cleared** → **armed** once range > r_colregs·(1 + ``latch_hysteresis``): a target produces one
  latched encounter per entry into the detection range. This is the hysteresis that stops thrashing
  at the exit boundary: right after a release the target may still look "closing" (noisy TCPA ≈ 0
  near the CPA), but it cannot re-latch until it has left and re-entered.

Known limitation: a cleared target that turns back towards the own ship *inside* the re-arm range
gets no new role until it has left that range (the compliance scorer follows the same rule).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from sb3_colregs.colregs.encounters import ColregsConfig, Encounter, _codes, _gate, _kinematics

__all__ = ["RoleTracker", "latch_intervals"]


class RoleTracker:
    """Latches the encounter role of each target until it is past and clear (Rule 13(d)).

    :param n_targets: number of targets M (fixed until the next :meth:`reset`).
    :param config: thresholds; default :class:`ColregsConfig`.
    :param own_length: own-ship length in m (size margin of the exit distance).
    :param ts_length: (M,) or scalar target lengths in m.
    """

    def __init__(
        self,
        n_targets: int = 0,
        config: ColregsConfig | None = None,
        own_length: float = 0.0,
        ts_length: ArrayLike | None = None,
    ) -> None:
        self.config = config or ColregsConfig()
        cfg = self.config
        self._r_rearm = np.array(cfg.r_colregs * (1.0 + cfg.latch_hysteresis))
        self.reset(n_targets, own_length, ts_length)

    def reset(self, n_targets: int, own_length: float = 0.0, ts_length: ArrayLike | None = None) -> None:
        """Forget all roles (start of an episode).

        :param n_targets: number of targets M.
        :param own_length: own-ship length in m.
        :param ts_length: (M,) or scalar target lengths in m; None = 0 (no size margin).
        """
        if n_targets < 0:
            raise ValueError(f"RoleTracker.reset: n_targets must be >= 0, got {n_targets}")
        self.n_targets = int(n_targets)
        lengths = np.zeros(self.n_targets) if ts_length is None else np.asarray(ts_length, dtype=np.float64)
        r_min_eff = self.config.effective_distances(own_length, lengths)[2]
        self._r_exit = np.broadcast_to(self.config.clear_factor * r_min_eff, (self.n_targets,)).copy()
        self._roles = np.zeros(self.n_targets, dtype=np.int8)
        self._cleared = np.zeros(self.n_targets, dtype=bool)
        self._busy = False  # any target latched or cleared

    @property
    def roles(self) -> np.ndarray:
        """(M,) int8 latched :class:`Encounter` codes (a copy)."""
        return self._roles.copy()

    @property
    def latched(self) -> np.ndarray:
        """(M,) bool, True where a role is latched."""
        return self._roles != Encounter.NONE

    @property
    def exit_range(self) -> np.ndarray:
        """(M,) the past-and-clear release range clear_factor·R_min_eff in m."""
        return self._r_exit.copy()

    def update(
        self,
        own_pos: ArrayLike,
        own_course: float,
        own_speed: float,
        ts_pos: ArrayLike,
        ts_course: ArrayLike,
        ts_speed: ArrayLike,
    ) -> np.ndarray:
        """Advance one step with the current kinematics (course and speed over ground).

        :param own_pos: (2,) own position (north, east), m.
        :param own_course: own course over ground, rad.
        :param own_speed: own speed over ground, m/s.
        :param ts_pos: (M, 2) target positions, m.
        :param ts_course: (M,) target courses over ground, rad.
        :param ts_speed: (M,) target speeds over ground, m/s.
        :return: (M,) int8 latched codes (a fresh array).
        """
        z, w, oc, ou, tc, tu = _kinematics(own_pos, own_course, own_speed, ts_pos, ts_course, ts_speed)
        pv, rng, gate = _gate(z, w, self.config)
        roles = self._roles
        if gate.shape != roles.shape:
            raise ValueError(f"RoleTracker.update: got {gate.shape[0] if gate.ndim else 1} targets, "
                             f"expected {self.n_targets} (call reset(n_targets))")
        if self._busy:
            beyond = rng > self._r_rearm
            release = (roles != 0) & (((pv >= 0.0) & (rng > self._r_exit)) | beyond)
            cleared = (self._cleared | release) & ~beyond
            if release.any():
                roles = np.where(release, 0, roles).astype(np.int8, copy=False)
            need = gate & (roles == 0) & ~cleared  # targets that may enter a role now
        else:
            # Nothing latched and nothing cleared (most steps of an episode): entry is the only transition.
            cleared = self._cleared
            need = gate
        # A role can only be entered through the gate, so the sector lookups run only when an armed target
        # passes it (a few steps per encounter); elsewhere the codes would not change anything.
        if need.any():
            roles = np.where(need, _codes(z, oc, ou, tc, tu, gate, self.config), roles)
        self._roles = roles
        self._cleared = cleared
        self._busy = bool(roles.any() or cleared.any())
        return roles.copy()


def latch_intervals(
    codes: np.ndarray, past: np.ndarray, rng: np.ndarray, r_exit: float, r_rearm: float
) -> list[tuple[int, int, int]]:
    """Offline twin of :class:`RoleTracker` for one target over a whole episode (event jumping).

    Gives exactly the latched roles that stepping :class:`RoleTracker` would give, in O(events)
    Python iterations instead of O(T).

    :param codes: (T,) stateless :func:`classify` codes of this target.
    :param past: (T,) bool, TCPA ≤ 0 (p·v ≥ 0).
    :param rng: (T,) range in m.
    :param r_exit: past-and-clear release range in m.
    :param r_rearm: re-arm range r_colregs·(1 + latch_hysteresis) in m.
    :return: list of ``(start, stop, role)``: the role is latched for sample indices start ≤ t < stop
        (stop = T if still latched at the end).
    """
    t_max = codes.shape[0]
    beyond = rng > r_rearm
    release = (past & (rng > r_exit)) | beyond
    has_role = codes != 0
    out: list[tuple[int, int, int]] = []
    t = 0
    while t < t_max:
        nz = np.flatnonzero(has_role[t:])
        if nz.size == 0:
            break
        start = t + int(nz[0])
        rel = np.flatnonzero(release[start + 1:])
        if rel.size == 0:
            out.append((start, t_max, int(codes[start])))
            break
        stop = start + 1 + int(rel[0])
        out.append((start, stop, int(codes[start])))
        # Cleared at `stop`; re-armed at the first sample beyond the re-arm range (entry may happen
        # in that same sample, as in RoleTracker.update).
        arm = np.flatnonzero(beyond[stop:])
        if arm.size == 0:
            break
        t = stop + int(arm[0])
    return out
