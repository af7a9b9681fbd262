"""Aggregation of team episode records per (learner, opponent), and the strategy degradation rate.

A *team episode record* is what :func:`~sb3_colregs.evaluation.team_runner.run_team_evaluation` writes (one line
of ``episodes.jsonl``): ``learner``, ``opponent``, ``seed``, ``episode``, ``outcome`` and the fields of
:func:`~sb3_colregs.evaluation.team_runner.team_episode_record`. Crashed episodes (``status == "error"``) are
counted in ``n_failed`` and left out of every metric.

Per (learner, opponent), pooled over every finished episode of every seed (a win rate is a binomial proportion
of episodes, so it is pooled like one rather than averaged over seeds):

=================================  ==============================================================================
``n``                              finished episodes
``win`` / ``loss`` / ``draw``      ``{"k", "rate", "ci95"}``: count, k / n and the 95 % Wilson interval
                                   (:func:`~sb3_colregs.teams.metrics.outcome_rates`)
``reasons``                        episodes per end reason (``zone_breached``, ``opponents_out``, ``time_limit`` …)
``collisions``                     ships of the learning team, summed over the episodes: ``team_team`` (with a
                                   teammate, an opponent or the escorted ship), ``team_neutral`` (with a neutral),
                                   ``any``; ``episodes`` with at least one; ``opponent_neutral`` (opponent ships
                                   that hit a neutral)
``compliance``                     COLREGs towards the neutrals: ``n_encounters``, ``n_compliant`` (summed over the
                                   team and the episodes), ``rate`` = Σ compliant / Σ encounters and ``score`` (the
                                   continuous one, pooled alike; None without encounters)
``energy_mj``, ``duration_s``,     mean and sample std (ddof = 1) over the episodes: the learning team's propulsion
``steps``, ``episode_return``      energy, the episode length (simulated s and steps), the mean agent return
``decision_ms``                    mean learner call time, pooled over calls
=================================  ==============================================================================

:func:`team_degradation` is the paper's strategy degradation rate: the drop of the pooled win rate from the
opponents met in training to the held-out ones
(:func:`~sb3_colregs.teams_training.evaluation.strategy_degradation`), with the Wilson interval of each side.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from sb3_colregs.envs.metrics import pooled_compliance_rate, pooled_compliance_score
from sb3_colregs.evaluation.aggregate import finished, mean_std
from sb3_colregs.teams.metrics import outcome_rates, wilson_interval
from sb3_colregs.teams_training.evaluation import strategy_degradation

__all__ = ["team_cell", "team_degradation", "team_summary"]


def _stats(values: Sequence[Any]) -> dict[str, Any]:
    m = mean_std(values)
    return {"mean": m["mean"], "std": m["std"]}


def team_cell(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The metrics of one (learner, opponent) pair (module docstring).

    :param records: that pair's episode records (crashed ones included).
    :return: ``{"n", "n_failed", "win", "loss", "draw", "reasons", "collisions", "compliance", "energy_mj",
        "duration_s", "steps", "episode_return", "decision_ms"}``.
    """
    eps = finished(records)
    out: dict[str, Any] = {**outcome_rates(eps), "n_failed": len(records) - len(eps)}
    reasons: dict[str, int] = {}
    for r in eps:
        reasons[str(r["reason"])] = reasons.get(str(r["reason"]), 0) + 1
    out["reasons"] = reasons
    out["collisions"] = {
        "team_team": sum(int(r["team_collisions"]) for r in eps),
        "team_neutral": sum(int(r["neutral_collisions"]) for r in eps),
        "any": sum(int(r["collisions"]) for r in eps),
        "episodes": sum(int(r["collisions"]) > 0 for r in eps),
        "opponent_neutral": sum(int(r["opponent_neutral_collisions"]) for r in eps),
    }
    out["compliance"] = {
        "n_encounters": sum(int(r["n_encounters"]) for r in eps),
        "n_compliant": sum(int(r["n_compliant"]) for r in eps),
        "rate": pooled_compliance_rate(eps),
        "score": pooled_compliance_score(eps),
    }
    for key in ("energy_mj", "duration_s", "steps", "episode_return"):
        out[key] = _stats([r.get(key) for r in eps])
    calls = [(float(r["decision_ms_mean"]), int(r.get("steps") or 0)) for r in eps
             if r.get("decision_ms_mean") is not None]
    total = sum(c for _, c in calls)
    out["decision_ms"] = sum(m * c for m, c in calls) / total if total else None
    return out


def team_summary(records: Iterable[dict[str, Any]]) -> dict[str, dict[str, dict[str, Any]]]:
    """Per learner, per opponent: :func:`team_cell` of its records (both in order of first appearance).

    :param records: team episode records of any learners, opponents and seeds.
    :return: ``{learner: {opponent: cell}}``.
    """
    groups: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for r in records:
        groups.setdefault(str(r["learner"]), {}).setdefault(str(r["opponent"]), []).append(r)
    return {learner: {opp: team_cell(rs) for opp, rs in opps.items()} for learner, opps in groups.items()}


def team_degradation(summary: dict[str, dict[str, dict[str, Any]]], held_out: Sequence[str]
                     ) -> dict[str, dict[str, Any]]:
    """The strategy degradation rate of every learner (module docstring).

    :param summary: :func:`team_summary` output.
    :param held_out: the opponents not met in training; every other opponent of a learner counts as seen.
    :return: ``{learner: {"seen", "unseen", "seen_win_rate", "unseen_win_rate", "seen_ci95", "unseen_ci95",
        "drop", "relative"}}``; empty without ``held_out``; a learner without finished episodes on either side
        is left out.
    """
    if not held_out:
        return {}
    out: dict[str, dict[str, Any]] = {}
    for learner, cells in summary.items():
        seen = [o for o in cells if o not in held_out and cells[o]["n"]]
        unseen = [o for o in cells if o in held_out and cells[o]["n"]]
        if not seen or not unseen:
            continue
        d: dict[str, Any] = {"seen": seen, "unseen": unseen, **strategy_degradation(cells, seen, unseen)}
        for label, names in (("seen", seen), ("unseen", unseen)):
            k = sum(cells[o]["win"]["k"] for o in names)
            n = sum(cells[o]["n"] for o in names)
            d[f"{label}_ci95"] = list(wilson_interval(k, n))
        out[learner] = d
    return out
