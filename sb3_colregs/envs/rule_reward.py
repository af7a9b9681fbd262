"""The ``"rules"`` compliance reward: potential-based shaping plus the scorer's verdict at each encounter's end.

The paper's compliance term (:func:`~sb3_colregs.envs.reward.compliance_term`) pays a little every step while a
role is latched: a ship earns most by turning early and staying turned, whatever the scorer later says about the
encounter (a 25° turn held for 300 steps earns more than a 35° turn released at the CPA, though only the second is
readily apparent under Rule 8). ``RewardConfig(compliance="rules")`` replaces it by two parts:

1. **Shaping** ``F = γ_s·Φ(s') − Φ(s)`` with the paper's per-step term as the potential Φ (starboard turn for
   give-way roles, any clear turn when overtaking, minus the deviation when standing on, waived under Rule
   17(a)(ii)); Φ = 0 after a terminal step. Potential-based shaping leaves the optimal policy unchanged when γ_s
   equals the agent's discount (Ng, Harada & Russell, "Policy invariance under reward transformations", ICML
   1999); it only makes the direction of a compliant manoeuvre visible early. The default γ_s = 0.99 is the
   discount of the ``tesac`` hyperparameters (``hyperparams/tesac.yml``).
2. **Verdict** of every scored encounter, once: ``c_verdict·(+1 if compliant else −1) + c_rule_score·(score − 1)``
   with ``compliant`` and the continuous ``score`` of :func:`~sb3_colregs.colregs.score_episode` — the same rule
   logic that evaluates the controller (Rules 8, 13–17, the safety domain, precedence). An encounter is paid
   ``verdict_delay`` s after the world's role tracker released it (the scorer judges a course filtered over 10 s,
   which needs the samples after the release), on the episode's trajectory so far; at the end of the episode every
   encounter not yet paid is paid from the whole trajectory, the still-open ones included, as the evaluation
   scores them. So the verdicts of an episode sum to the evaluation's verdicts of the same episode; the one
   exception is an encounter whose precedence (Rule 2(b) windows) depends on another encounter still open at its
   payment, which is paid as it stood then.

Scale of the defaults (20 and 20): a readily apparent give-way manoeuvre moves the ship ~300 m off its route for
~200 s, which costs ``γ·c_path·300/100·200 ≈ 18`` of efficiency reward with the paper's constants; one verdict
outweighs it, and the collision penalty (``α·C_coll = 150``) still outweighs all verdicts of an episode.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sb3_colregs.colregs import ColregsConfig, Encounter, EncounterResult, EpisodeCompliance, score_episode

__all__ = ["VerdictLedger", "encounter_verdict", "shaping"]


def shaping(potential: float, previous: float, gamma: float, terminal: bool) -> float:
    """Potential-based shaping ``γ·Φ(s') − Φ(s)``, with ``Φ(s') = 0`` when ``s'`` is terminal.

    :param potential: Φ(s') after the step.
    :param previous: Φ(s) before it.
    :param gamma: the shaping discount γ_s.
    :param terminal: the step ended the episode (not a time-limit truncation, which SB3 bootstraps through).
    :return: the shaping reward.
    """
    return (0.0 if terminal else gamma * potential) - previous


def encounter_verdict(result: EncounterResult, c_verdict: float, c_rule_score: float) -> float:
    """``c_verdict·(±1) + c_rule_score·(score − 1)`` of one scored encounter (module docstring, item 2).

    :param result: the encounter as :func:`~sb3_colregs.colregs.score_episode` scored it.
    :param c_verdict: reward for a compliant encounter (and penalty for a failed one).
    :param c_rule_score: weight of the continuous score's shortfall.
    :return: the verdict reward.
    """
    return c_verdict * (1.0 if result.compliant else -1.0) + c_rule_score * (float(result.score) - 1.0)


class VerdictLedger:
    """Pays each encounter of an episode once (module docstring, item 2).

    :param colregs: the COLREGs thresholds the evaluation scores with (the env's ``world.colregs``).
    :param c_verdict: see :func:`encounter_verdict`.
    :param c_rule_score: see :func:`encounter_verdict`.
    :param delay: s after a release before the encounter is scored.
    """

    def __init__(self, colregs: ColregsConfig, c_verdict: float, c_rule_score: float, delay: float) -> None:
        self.colregs = colregs
        self.c_verdict = c_verdict
        self.c_rule_score = c_rule_score
        self.delay = delay
        self.reset(0)

    def reset(self, n_targets: int) -> None:
        """Start an episode.

        :param n_targets: number of targets in the world.
        """
        self._roles = np.zeros(n_targets, dtype=np.int8)
        self._due: list[float] = []
        self._paid: set[tuple[int, float]] = set()
        #: Every encounter paid so far this episode: (target, t_start, compliant, reward).
        self.paid: list[tuple[int, float, bool, float]] = []
        #: The score of the whole episode, set by the last :meth:`update` (``done``): the episode metrics reuse it.
        self.final: EpisodeCompliance | None = None

    def update(self, world: Any, done: bool) -> float:
        """The verdict reward of this step.

        :param world: the :class:`~sb3_colregs.world.world.World` after the step (``roles``, ``time``,
            ``trajectory()``).
        :param done: the episode ends with this step (terminated or truncated): pay everything not paid yet.
        :return: the sum of the verdicts paid now (0 on most steps).
        """
        roles = np.asarray(world.roles, dtype=np.int8)
        released = (self._roles != Encounter.NONE) & (roles != self._roles)
        self._roles = roles.copy()
        now = float(world.time)
        if released.any():
            self._due.append(now + self.delay)
        if not done and not (self._due and self._due[0] <= now):
            return 0.0
        self._due = [t for t in self._due if t > now] if not done else []
        result = score_episode(world.trajectory(), self.colregs)
        if done:
            self.final = result
        total = 0.0
        for e in result.encounters:
            key = (int(e.target), round(float(e.t_start), 6))
            if key in self._paid or not (done or e.complete):
                continue
            self._paid.add(key)
            value = encounter_verdict(e, self.c_verdict, self.c_rule_score)
            self.paid.append((key[0], key[1], bool(e.compliant), value))
            total += value
        return total
