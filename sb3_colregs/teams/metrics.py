"""Episode metrics of a team episode and the win / loss / draw rates of several, with Wilson intervals.

:class:`TeamEpisodeMetrics` is what ``info[agent]["episode_metrics"]`` holds (as :meth:`~TeamEpisodeMetrics.to_dict`)
at the end of a :class:`~sb3_colregs.teams.env.ColregsTeamEnv` episode, from the learning team's point of view:
the outcome and why, the ships each team lost, the collisions, the COLREGs compliance of the learning team's ships
towards the neutral vessels (each ship's trajectory against the neutrals' scored by
:func:`~sb3_colregs.colregs.score_episode`, encounters pooled over the ships with the package's one definition,
:func:`~sb3_colregs.envs.metrics.pooled_compliance_rate`) and the propulsion energy.

:func:`wilson_interval` (from :mod:`sb3_colregs.stats`) is the 95 % Wilson score interval of a binomial proportion.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

from sb3_colregs.colregs import EpisodeCompliance
from sb3_colregs.envs.metrics import pooled_compliance_rate, pooled_compliance_score
from sb3_colregs.stats import wilson_interval

__all__ = ["LOST_STATUSES", "TeamEpisodeMetrics", "outcome_rates", "team_episode_metrics", "wilson_interval"]


@dataclass
class TeamEpisodeMetrics:
    """One finished team episode, from the learning team's point of view (SI units).

    :param task: the task.
    :param learning_team: ``"blue"`` or ``"red"``.
    :param outcome: ``"win"``, ``"loss"`` or ``"draw"`` (None if the episode had not ended).
    :param reason: why it ended (``ColregsTeamEnv.reason``).
    :param duration_s: simulated time, s.
    :param win: outcome is a win (for means over episodes).
    :param loss: outcome is a loss.
    :param draw: outcome is a draw.
    :param n_team: ships of the learning team.
    :param team_lost: of them, put out of play against the team's will (captured, collided, aground, off the chart).
    :param opponents_out: opponent ships out of play (captured, collided, aground, off the chart; not escaped).
    :param collisions: learning-team ships in a collision with any vessel.
    :param neutral_collisions: learning-team ships in a collision with a neutral vessel.
    :param opponent_neutral_collisions: opponent ships in a collision with a neutral vessel.
    :param groundings: learning-team ships aground.
    :param n_encounters: COLREGs encounters of the learning team's ships with neutrals, pooled.
    :param n_compliant: of them, compliant.
    :param compliance_rate: n_compliant / n_encounters (None without encounters).
    :param compliance_score: mean continuous encounter score (None without encounters).
    :param energy_mj: propulsion energy of the learning team, MJ.
    :param episode_return: mean undiscounted return over the learning team's agents.
    :param per_ship: per agent: name, status, collisions, neutral collisions, encounters, compliant, energy,
        return.
    """

    task: str
    learning_team: str
    outcome: str | None
    reason: str
    duration_s: float
    win: bool
    loss: bool
    draw: bool
    n_team: int
    team_lost: int
    opponents_out: int
    collisions: int
    neutral_collisions: int
    opponent_neutral_collisions: int
    groundings: int
    n_encounters: int
    n_compliant: int
    compliance_rate: float | None
    compliance_score: float | None
    energy_mj: float
    episode_return: float
    per_ship: list[dict[str, Any]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """The JSON-able dict of ``info[agent]["episode_metrics"]``."""
        return asdict(self)


#: Statuses of a ship put out of play against its team's will (an evader's escape is not one).
LOST_STATUSES: tuple[str, ...] = ("captured", "collided", "grounded", "out_of_area")


def team_episode_metrics(
    *,
    task: str,
    learning_team: str,
    outcome: str | None,
    reason: str,
    duration_s: float,
    agents: Sequence[str],
    status: Sequence[str],
    opponent_status: Sequence[str],
    team_collisions: Sequence[int],
    neutral_collisions: Sequence[int],
    opponent_neutral_collisions: int,
    energy_mj: Sequence[float],
    compliance: Sequence[EpisodeCompliance],
    returns: Sequence[float],
) -> TeamEpisodeMetrics:
    """Assemble :class:`TeamEpisodeMetrics` from per-ship facts (the env's bookkeeping; one entry per agent)."""
    per_ship = []
    for k, name in enumerate(agents):
        c = compliance[k]
        per_ship.append({
            "name": name, "status": status[k], "collisions": int(team_collisions[k]),
            "neutral_collisions": int(neutral_collisions[k]), "n_encounters": len(c.encounters),
            "n_compliant": int(c.n_compliant or 0), "compliance_score": c.mean_score,
            "energy_mj": float(energy_mj[k]), "episode_return": float(returns[k]),
        })
    n_enc = sum(s["n_encounters"] for s in per_ship)
    return TeamEpisodeMetrics(
        task=task, learning_team=learning_team, outcome=outcome, reason=reason, duration_s=float(duration_s),
        win=outcome == "win", loss=outcome == "loss", draw=outcome == "draw", n_team=len(agents),
        team_lost=sum(s in LOST_STATUSES for s in status),
        opponents_out=sum(s in LOST_STATUSES for s in opponent_status),
        collisions=sum(int(c > 0) for c in team_collisions),
        neutral_collisions=sum(int(c > 0) for c in neutral_collisions),
        opponent_neutral_collisions=int(opponent_neutral_collisions),
        groundings=sum(s == "grounded" for s in status),
        n_encounters=n_enc, n_compliant=sum(s["n_compliant"] for s in per_ship),
        compliance_rate=pooled_compliance_rate(per_ship), compliance_score=pooled_compliance_score(per_ship),
        energy_mj=float(sum(energy_mj)),
        episode_return=float(sum(returns) / len(returns)) if len(returns) else 0.0, per_ship=per_ship,
    )


def outcome_rates(episodes: Iterable[TeamEpisodeMetrics | Mapping[str, Any]]) -> dict[str, Any]:
    """Win / loss / draw counts and rates with 95 % Wilson intervals over episodes (metrics or their dicts).

    :return: ``{"n": N, "win": {"k", "rate", "ci95"}, "loss": {...}, "draw": {...}}``.
    """
    outs = [e.outcome if isinstance(e, TeamEpisodeMetrics) else e.get("outcome") for e in episodes]
    n = len(outs)
    res: dict[str, Any] = {"n": n}
    for o in ("win", "loss", "draw"):
        k = sum(x == o for x in outs)
        res[o] = {"k": k, "rate": k / n if n else None, "ci95": list(wilson_interval(k, n))}
    return res
